#!/usr/bin/python3
"""Table II's variants x training seeds through Dask distributed.

    table2_sweep.py --dir DIR [--seeds 1,2,3] [--steps N] [--stage1-steps N]
                    [--variants stage1,cac,unrestricted,to0.5,to0.25[,cac_anchor,cac_gate,
                                cac_floor,cac_halve]]
                    [--workers 2 | --scheduler tcp://HOST:PORT] [--table2 PATH]
                    [--no-baselines] [-- EXTRA TABLE2 FLAGS...]

Every task is one `table2` process (experiments/table2.c) with `--dir DIR/seed-S --variant V
--seed S --steps N` and the extra flags after `--`, its output appended to DIR/seed-S/V.log.
For each seed, stage1 runs first and the stage-2 variants start from that seed's
DIR/seed-S/stage1.final.cac (a dependency in the task graph); to0.5 and to0.25 depend on
nothing. Two tasks never train the same variant of the same seed at once (an flock on
DIR/seed-S/V.lock), so a second sweep on the same DIR waits for the first.

Resume: table2 continues from DIR/seed-S/V.ckpt.cac and says "already done" for a variant
whose V.result exists, so running the same command again after a stop (Ctrl-C, SIGTERM, a
lost worker) continues where the grid was. A table2 process dies with the worker that
started it (PR_SET_PDEATHSIG), so a stopped sweep leaves no training behind.

Without --scheduler the sweep starts a LocalCluster of --workers worker processes with one
thread each (one table2 at a time per worker); with --scheduler it connects to a running
scheduler (dask-scheduler / dask-worker, docs/experiments/sweeps.md), whose workers must see
DIR and the table2 binary at the same absolute paths as this machine.

Baselines, unless --no-baselines: the reactive rule (experiments/auv_reactive) and the pursuit
controller (the unshielded line of examples/shield_auv) on the same evaluation layouts
(--eval-seed, --episodes of the extra flags, table2's defaults 1001 and 100) into
DIR/reactive.txt and DIR/pursuit.txt, when those programs are built: auv_reactive beside
table2, shield_auv beside it or in the build's examples/ next to its experiments/.

At the end: `table2 --dir DIR/seed-S --report` for each seed and the table over seeds
(table2_seeds.py) in DIR/table2_seeds.{md,csv} and DIR/table2_seeds_per_seed.csv. A task
log of every run is appended to DIR/sweep_tasks.csv, the command line to DIR/sweep.log.

Exit status: 0 when every task finished, 1 when one failed (its log is named), 2 on bad
arguments, 130 when stopped.
"""

import argparse
import csv
import datetime
import hashlib
import json
import logging
import os
import shlex
import shutil
import signal
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from table2_variants import NAMES as VARIANTS, PAPER as DEFAULT_VARIANTS, STAGE2  # noqa: E402

# Set by the sweep per task; the extra flags may not name them.
RESERVED = ("--dir", "--variant", "--seed", "--steps", "--report")
# Read from the extra flags by the sweep (flag_value), so they must be written in full.
READ = ("--eval-seed", "--episodes", "--env-options", "--stage2-options")
# The first tasks of a seed's longest chain go first (Dask runs higher priorities first).
PRIORITY = {v: 30 if v == "stage1" else 20 if v in STAGE2 else 10 for v in VARIANTS}
REPO = os.path.dirname(os.path.dirname(HERE))


# ---- the tasks (run on the workers: they import what they use) ----


def _run_logged(cmd, log_path, lock_path, cwd):
    """Runs cmd with stdout and stderr appended to log_path, under an exclusive flock on
    lock_path; the child gets SIGTERM if the thread that started it dies (the worker process
    is killed). Returns (returncode, the output of this run, start, end)."""
    import ctypes
    import fcntl
    import signal as sig
    import subprocess
    import time as t

    preexec = None
    if sys.platform.startswith("linux"):
        prctl = ctypes.CDLL(None, use_errno=True).prctl
        parent = os.getpid()

        def preexec():  # PR_SET_PDEATHSIG = 1; the parent may already be gone
            prctl(1, int(sig.SIGTERM), 0, 0, 0)
            if os.getppid() != parent:
                os._exit(143)

    with open(lock_path, "a") as lock:
        asked = t.time()
        fcntl.flock(lock, fcntl.LOCK_EX)  # another sweep's task on the same files: wait
        waited = t.time() - asked
        with open(log_path, "ab") as log:
            offset = log.tell()
            try:
                from distributed import get_worker

                where = get_worker().address
            except Exception:  # not in a worker (a direct call)
                where = "pid %d" % os.getpid()
            log.write(("# %s on %s: %s\n" % (t.strftime("%Y-%m-%d %H:%M:%S"), where,
                                              " ".join(shlex.quote(c) for c in cmd))).encode())
            log.flush()
            start = t.time()
            rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                cwd=cwd, preexec_fn=preexec).returncode
            end = t.time()
    with open(log_path, "rb") as f:
        f.seek(offset)
        out = f.read().decode("utf-8", "replace")
    return rc, out, start, end, where, waited


def run_table2(binary, folder, variant, seed, steps, extra, after=None):
    """One table2 process: DIR/seed-S, variant V. `after` is the result of the task this one
    waits for (stage 1 of the same seed), unused but for the dependency. Raises when table2
    fails, which fails the tasks that depend on this one."""
    if not os.access(binary, os.X_OK):
        raise RuntimeError("%s is not an executable on this worker" % binary)
    os.makedirs(folder, exist_ok=True)
    cmd = [binary, "--dir", folder, "--variant", variant, "--seed", str(seed),
           "--steps", str(steps)] + list(extra)
    log_path = os.path.join(folder, variant + ".log")
    rc, out, start, end, where, waited = _run_logged(
        cmd, log_path, os.path.join(folder, variant + ".lock"), folder)
    if rc != 0:
        tail = "\n".join(out.splitlines()[-5:])
        raise RuntimeError("table2 --variant %s --seed %s exited with %d (%s):\n%s"
                           % (variant, seed, rc, log_path, tail))
    if "] already done" in out:
        status = "already done"
    elif "] resuming from" in out:
        status = "resumed"
    else:
        status = "trained"
    with open(os.path.join(folder, variant + ".result")) as f:
        line = f.readline().strip()
    return {"seed": seed, "variant": variant, "status": status, "start": start, "end": end,
            "worker": where, "log": log_path, "result": line, "waited": waited}


def run_baseline(name, cmd, out_path):
    """A baseline program's output to out_path (through a rename: a file there is complete).
    Skipped when out_path exists."""
    if os.path.exists(out_path):
        now = time.time()
        return {"seed": "-", "variant": name, "status": "already done", "start": now, "end": now,
                "worker": "-", "log": out_path, "result": "", "waited": 0.0}
    folder = os.path.dirname(out_path)
    tmp = out_path + ".tmp"
    if os.path.exists(tmp):
        os.remove(tmp)
    rc, out, start, end, where, waited = _run_logged(cmd, tmp, out_path + ".lock", folder)
    if rc != 0:
        raise RuntimeError("%s exited with %d (%s):\n%s" % (name, rc, tmp, out[-800:]))
    os.replace(tmp, out_path)
    return {"seed": "-", "variant": name, "status": "done", "start": start, "end": end,
            "worker": where, "log": out_path, "result": out.strip().splitlines()[-1],
            "waited": waited}


# ---- the client ----


def parse_seeds(text):
    """'1,2,3' or '1-5' or '1-3,7' -> [1, 2, 3, 7]."""
    seeds = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            lo, hi = part.split("-", 1)
            seeds.extend(range(int(lo), int(hi) + 1))
        elif part:
            seeds.append(int(part))
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ValueError("seeds must be distinct non-negative integers: %r" % text)
    return seeds


def flag_value(extra, name, default):
    """The value of `name VALUE` or `name=VALUE` in the extra table2 flags (the last one wins,
    as in table2)."""
    value = default
    for i, a in enumerate(extra):
        if a == name and i + 1 < len(extra):
            value = extra[i + 1]
        elif a.startswith(name + "="):
            value = a[len(name) + 1:]
    return value


def find_binary(name, given):
    if given:
        return os.path.abspath(given)
    for root in (REPO, os.getcwd()):
        p = os.path.join(root, "build", "experiments", name)
        if os.access(p, os.X_OK):
            return p
    return None


def beside(binary, name):
    """The program `name` of the same build as `binary` (build/experiments/table2): in the
    same folder, else in the build's examples/ (where shield_auv is built), else None."""
    here = os.path.dirname(binary)
    for folder in (here, os.path.join(os.path.dirname(here), "examples")):
        p = os.path.join(folder, name)
        if os.access(p, os.X_OK):
            return p
    return None


def read_result(path):
    with open(path) as f:
        return f.readline().rstrip("\r\n").split(",")


def check_existing(dir_, seeds, variants, steps_of, eval_seed, episodes, env_options,
                   stage2_options=""):
    """A finished variant is not trained again (table2 says "already done"), so a result of
    another budget, evaluation, environment (when its line records one) or, for a stage-2
    variant, other --stage2-options (when its log names them) would stay in the table
    unnoticed: refuse instead."""
    import table2_seeds

    problems = []
    for s in seeds:
        for v in variants:
            path = os.path.join(dir_, "seed-%d" % s, v + ".result")
            if not os.path.exists(path):
                continue
            f = read_result(path)
            have = {"steps": f[2], "seed": f[3], "eval seed": f[4], "episodes": f[5]}
            want = {"steps": str(steps_of(v)), "seed": str(s), "eval seed": str(eval_seed),
                    "episodes": str(episodes)}
            if len(f) in (14, 21):
                have["env options"], want["env options"] = repr(f[-1]), repr(env_options)
            logged = table2_seeds.recorded_stage2(os.path.dirname(path), v) if v in STAGE2 else None
            if logged is not None:
                have["stage-2 options"], want["stage-2 options"] = (repr(logged),
                                                                    repr(stage2_options))
            for k in have:
                if have[k] != want[k]:
                    problems.append("%s: %s %s, this sweep asks %s" % (path, k, have[k], want[k]))
            s1 = os.path.join(dir_, "seed-%d" % s, "stage1.result")
            if v in STAGE2 and (not os.path.exists(s1) or
                                os.path.getmtime(s1) > os.path.getmtime(path)):
                problems.append("%s: continued another stage 1 (stage1.result is %s)"
                                % (path, "newer" if os.path.exists(s1) else "missing"))
    return problems


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None):
    p = argparse.ArgumentParser(
        description="Table II's variants x seeds grid through Dask distributed; extra table2 "
        "flags after --.", epilog="Example: table2_sweep.py --dir runs --seeds 1-3 --steps "
        "1000000 -- --validation-episodes 200")
    p.add_argument("--dir", required=True, help="results folder (DIR/seed-S/ per seed)")
    p.add_argument("--seeds", default="1,2,3", help="training seeds, e.g. 1,2,3 or 1-5 (1,2,3)")
    p.add_argument("--steps", type=int, default=100000,
                   help="environment steps per stage (table2 --steps; default 100000)")
    p.add_argument("--stage1-steps", type=int, default=None,
                   help="stage 1's budget if not --steps (stage 2 and trade-offs keep --steps)")
    p.add_argument("--variants", default=",".join(DEFAULT_VARIANTS),
                   help="a subset of %s (default: the first five; stage1 is added when a "
                   "stage-2 variant is named)" % ",".join(VARIANTS))
    p.add_argument("--workers", type=int, default=2,
                   help="LocalCluster worker processes, one thread each (default 2)")
    p.add_argument("--scheduler", default=None,
                   help="a running Dask scheduler (tcp://host:port) instead of a LocalCluster")
    p.add_argument("--table2", default=None,
                   help="the table2 binary (default: build/experiments/table2 of the repository "
                   "or of the working directory)")
    p.add_argument("--no-baselines", action="store_true",
                   help="do not run auv_reactive and shield_auv's pursuit controller")
    p.add_argument("--pursuit-agent", default=os.path.join(REPO, "models", "auv_pool.cac"),
                   help="any auv_pool agent for shield_auv (its unshielded line is the "
                   "pursuit controller alone; default models/auv_pool.cac)")
    p.add_argument("--no-report", action="store_true", help="skip the reports at the end")
    p.add_argument("extra", nargs="*", help="table2 flags, after --")
    a = p.parse_args(argv)

    extra = list(a.extra)
    for token in extra:
        name = token.split("=", 1)[0]
        if not name.startswith("--"):
            continue
        if name in RESERVED:
            p.error("%s is set by the sweep (use the sweep's own flag)" % name)
        # table2's getopt_long would take an abbreviation the sweep does not see.
        for full in RESERVED + READ:
            if name != full and full.startswith(name):
                p.error("%s: write the flag in full (%s)" % (name, full))
    try:
        seeds = parse_seeds(a.seeds)
    except ValueError as e:
        p.error(str(e))
    variants = [v.strip() for v in a.variants.split(",") if v.strip()]
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        p.error("unknown variants %s" % ",".join(bad))
    if any(v in STAGE2 for v in variants) and "stage1" not in variants:
        variants.insert(0, "stage1")
    variants = [v for v in VARIANTS if v in variants]
    if a.steps <= 0 or (a.stage1_steps is not None and a.stage1_steps <= 0) or a.workers <= 0:
        p.error("--steps, --stage1-steps and --workers must be positive")
    binary = find_binary("table2", a.table2)
    if not binary or not os.access(binary, os.X_OK):
        p.error("no table2 binary (build it: make -C BUILD table2; or pass --table2 PATH)")
    stage1_steps = a.stage1_steps or a.steps
    steps_of = lambda v: stage1_steps if v == "stage1" else a.steps  # noqa: E731
    eval_seed = flag_value(extra, "--eval-seed", "1001")
    episodes = flag_value(extra, "--episodes", "100")
    env_options = flag_value(extra, "--env-options", "")
    stage2_options = flag_value(extra, "--stage2-options", "")

    dir_ = os.path.abspath(a.dir)
    os.makedirs(dir_, exist_ok=True)
    problems = check_existing(dir_, seeds, variants, steps_of, eval_seed, episodes, env_options,
                              stage2_options)
    if problems:
        print("table2_sweep: results of another run are in the way (table2 would keep them):",
              file=sys.stderr)
        for pr in problems:
            print("  " + pr, file=sys.stderr)
        print("  remove them (a stage 1 result with its seed's stage-2 results), or use "
              "another --dir", file=sys.stderr)
        return 2
    for s in seeds:
        os.makedirs(os.path.join(dir_, "seed-%d" % s), exist_ok=True)
    command = " ".join(shlex.quote(x) for x in [sys.executable, os.path.abspath(__file__)] +
                       list(sys.argv[1:] if argv is None else argv))
    now = datetime.datetime.now().isoformat(timespec="seconds")
    manifest = {"started": now, "command": command, "table2": binary, "seeds": seeds,
                "variants": variants, "steps": a.steps, "stage1_steps": stage1_steps,
                "extra": extra, "scheduler": a.scheduler or "LocalCluster(%d)" % a.workers}
    with open(os.path.join(dir_, "sweep.json.tmp"), "w") as f:
        json.dump(manifest, f, indent=1)
    os.replace(os.path.join(dir_, "sweep.json.tmp"), os.path.join(dir_, "sweep.json"))
    with open(os.path.join(dir_, "sweep.log"), "a") as f:
        f.write("%s %s\n" % (now, command))

    baselines = []
    if not a.no_baselines:
        reactive, shield = beside(binary, "auv_reactive"), beside(binary, "shield_auv")
        if reactive:
            cmd = [reactive, "--episodes", episodes, "--seed", eval_seed]
            if env_options:
                cmd += ["--env-options", env_options]
            baselines.append(("reactive", cmd, os.path.join(dir_, "reactive.txt")))
        if shield and os.path.exists(a.pursuit_agent) and not env_options:
            cmd = [shield, "--seed", eval_seed, "--layouts", episodes,
                   os.path.abspath(a.pursuit_agent)]
            baselines.append(("pursuit", cmd, os.path.join(dir_, "pursuit.txt")))
        elif env_options:
            print("table2_sweep: no pursuit baseline: shield_auv's certificate (%s) is of the "
                  "default environment" % a.pursuit_agent)

    signal.signal(signal.SIGTERM, _interrupt)
    from distributed import Client, LocalCluster, as_completed

    token = hashlib.sha1(json.dumps([dir_, binary, a.steps, stage1_steps, extra]).encode()
                         ).hexdigest()[:10]
    cluster = client = scratch = None
    failed, rows = [], []
    failed_tasks, what_of = set(), {}
    started = time.time()
    try:
        if a.scheduler:
            client = Client(a.scheduler, timeout="30s")
        else:
            # No dashboard: it needs bokeh and a port; the scheduler takes a free port, the
            # workers a scratch folder of this run's (not the shared /tmp/dask-worker-space).
            scratch = tempfile.mkdtemp(prefix="table2-sweep-")
            cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, scheduler_port=0,
                                   silence_logs=logging.ERROR, local_directory=scratch)
            client = Client(cluster)
        nworkers = len(client.scheduler_info()["workers"])
        print("table2_sweep: %s, %d workers; %d seeds x %d variants in %s (log: DIR/seed-S/V.log)"
              % (a.scheduler or cluster.scheduler_address, nworkers, len(seeds), len(variants),
                 dir_), flush=True)
        futures = []
        for s in seeds:
            folder = os.path.join(dir_, "seed-%d" % s)
            stage1 = None
            for v in variants:
                after = stage1 if v in STAGE2 else None
                f = client.submit(run_table2, binary, folder, v, s, steps_of(v), extra, after,
                                  key="table2-%s-seed%d-%s" % (v, s, token),
                                  priority=PRIORITY[v],
                                  pure=False)
                if v == "stage1":
                    stage1 = f
                futures.append(f)
                what_of[f.key] = (s, v)
        for name, cmd, out in baselines:
            f = client.submit(run_baseline, name, cmd, out, key="table2-%s-%s" % (name, token),
                              priority=40, pure=False)
            futures.append(f)
            what_of[f.key] = ("-", name)
        for f in as_completed(futures):
            if f.status == "finished":
                r = f.result()
                rows.append(r)
                fields = r["result"].split(",")
                what = (" success %.0f%% collision %.0f%%" % (100 * float(fields[6]),
                                                              100 * float(fields[7]))
                        if len(fields) >= 13 else "")
                if r["waited"] >= 1:
                    what += " (waited %.0f s for another run of it)" % r["waited"]
                print("[seed %s] %s: %s in %.0f s on %s%s" % (r["seed"], r["variant"],
                      r["status"], r["end"] - r["start"], r["worker"], what), flush=True)
            else:
                seed, variant = what_of[f.key]
                exc = f.exception() if f.status == "error" else f.status
                if variant in STAGE2 and ("stage1", seed) in failed_tasks:
                    exc = "not run: stage 1 of seed %s failed" % seed
                failed.append((f.key, exc))
                failed_tasks.add((variant, seed))
                print("table2_sweep: seed %s, %s failed: %s" % (seed, variant, exc),
                      file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        print("table2_sweep: stopped; the same command continues (table2 resumes from its "
              "checkpoints)", file=sys.stderr, flush=True)
        return 130
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        if scratch:
            shutil.rmtree(scratch, ignore_errors=True)
        write_task_log(dir_, now, rows, failed)
    print("table2_sweep: %d tasks finished, %d failed, %.0f s" % (len(rows), len(failed),
          time.time() - started), flush=True)
    if not a.no_report:
        report(dir_, binary, seeds)
    return 1 if failed else 0


def write_task_log(dir_, run, rows, failed):
    """Appends this run's tasks to DIR/sweep_tasks.csv (run: when the sweep started)."""
    path = os.path.join(dir_, "sweep_tasks.csv")
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(["run", "seed", "variant", "status", "start", "end", "seconds", "worker",
                        "log"])
        for r in sorted(rows, key=lambda r: r["start"]):
            w.writerow([run, r["seed"], r["variant"], r["status"], "%.3f" % r["start"],
                        "%.3f" % r["end"], "%.1f" % (r["end"] - r["start"]), r["worker"], r["log"]])
        for key, exc in failed:
            w.writerow([run, "", key, "failed", "", "", "", "", str(exc).splitlines()[0]])


def report(dir_, binary, seeds):
    import subprocess

    for s in seeds:
        folder = os.path.join(dir_, "seed-%d" % s)
        if any(n.endswith(".result") for n in os.listdir(folder)):
            with open(os.path.join(folder, "report.log"), "w") as log:
                subprocess.run([binary, "--dir", folder, "--report"], stdout=log,
                               stderr=subprocess.STDOUT)
    import table2_seeds

    table2_seeds.main(["--dir", dir_])


if __name__ == "__main__":
    sys.exit(main())
