#!/usr/bin/python3
"""The Table II sweep (experiments/sweep/) through Dask with two local workers, at a tiny
budget: 2 seeds x 5 variants, 2000 environment steps per variant.

    test_table2_sweep.py --table2 PATH --work DIR     (ctest; exit 77 = skipped)
    CAC_TABLE2=PATH pytest tests/experiments/test_table2_sweep.py

1. A sweep stopped (SIGTERM) once seed 1's CAC has a checkpoint: it exits 130 and leaves no
   table2 process behind.
2. The same command again: it finishes, seed 1's CAC resumes from its checkpoint, and every
   DIR/seed-S/V.result holds sane numbers; CAC and the unrestricted stage 2 started after
   their seed's stage 1 had ended; both workers ran tasks.
3. Once more: every task says "already done" and no file changes.
4. The aggregator's means and 95% intervals against a computation by hand on the same
   result lines, and on hand-written ones with known answers (three seeds, the rules'
   output files); its paired differences (--paired) the same way, and the pairs it refuses;
   rows of another environment kept apart.
5. The scripts' list of variants (experiments/sweep/table2_variants.py) names the same
   variants as `table2 --help`, and the same ones that continue a stage 1.

Skipped (exit 77, or pytest's skip) when the interpreter has no Dask distributed (Debian:
python3-distributed) or no table2 binary is given.
"""

import csv
import glob
import math
import os
import shutil
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SWEEP = os.path.join(ROOT, "experiments", "sweep", "table2_sweep.py")
SEEDS_PY = os.path.join(ROOT, "experiments", "sweep", "table2_seeds.py")
VARIANTS = ("stage1", "cac", "unrestricted", "to0.5", "to0.25")
SEEDS = (1, 2)
STEPS = 2000
EPISODES = 4
# Student t quantiles t(0.975, df) from a printed table, not from the code under test.
T975 = {1: 12.7062047362, 2: 4.30265272975}


class Skip(Exception):
    pass


class Failure(AssertionError):
    pass


def check(cond, what):
    if not cond:
        raise Failure(what)


def beside(table2, name):
    """Whether the sweep finds `name` for its baselines (table2_sweep.py's rule): beside
    table2, or in the build's examples/ next to its experiments/."""
    here = os.path.dirname(table2)
    return any(os.access(os.path.join(d, name), os.X_OK)
               for d in (here, os.path.join(os.path.dirname(here), "examples")))


def sweep_command(table2, work):
    return [sys.executable, SWEEP, "--dir", work, "--seeds", ",".join(map(str, SEEDS)),
            "--steps", str(STEPS), "--workers", "2", "--table2", table2, "--",
            "--episodes", str(EPISODES), "--validation-episodes", "0",
            "--checkpoint-every", "1000", "--options", "batch=16;buffer=4000"]


def processes_in(work):
    """Pids of the processes whose command line names the work folder (read from /proc)."""
    pids = []
    for d in glob.glob("/proc/[0-9]*"):
        try:
            with open(d + "/cmdline", "rb") as f:
                cmd = f.read().replace(b"\0", b" ").decode("utf-8", "replace")
        except OSError:
            continue
        if "table2" in cmd and work in cmd and "--variant" in cmd:
            pids.append(int(os.path.basename(d)))
    return pids


def signal_quietly(pid, sig):
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def read_fields(path):
    with open(path) as f:
        return f.readline().strip().split(",")


def snapshot(work):
    """Size and mtime of every file but the sweep's own logs (and the per-seed logs, which
    each run appends to)."""
    out = {}
    for dirpath, _, names in os.walk(work):
        for n in names:
            if n.endswith(".log") or n.startswith("sweep") or n.startswith("table2"):
                continue
            p = os.path.join(dirpath, n)
            st = os.stat(p)
            out[p] = (st.st_size, st.st_mtime_ns)
    return out


def task_rows(work):
    with open(os.path.join(work, "sweep_tasks.csv")) as f:
        return list(csv.DictReader(f))


def hand_interval(xs, t):
    """Mean and half-width of the 95% t interval, written out."""
    n = len(xs)
    mean = sum(xs) / n
    var = sum((x - mean) * (x - mean) for x in xs) / (n - 1)
    return mean, t * math.sqrt(var) / math.sqrt(n)


def close(a, b, tol, what):
    check(abs(a - b) <= tol, "%s: %r, by hand %r" % (what, a, b))


def run_sweep(table2, work):
    if not os.access(table2, os.X_OK):
        raise Skip("no table2 binary at %s" % table2)
    try:
        import distributed  # noqa: F401 (only whether it imports)
    except ImportError:
        raise Skip("%s has no Dask distributed (apt-get install python3-distributed)"
                   % sys.executable)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    cmd = sweep_command(table2, work)
    t0 = time.time()

    # 1. Stopped once seed 1's CAC has saved a checkpoint (after 1000 of its 2000 steps).
    with open(os.path.join(work, "stopped.out"), "w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
        ckpt = os.path.join(work, "seed-1", "cac.ckpt.cac")
        deadline = time.time() + 150
        while not os.path.exists(ckpt) and proc.poll() is None and time.time() < deadline:
            time.sleep(0.01)
        check(proc.poll() is None, "the sweep ended before seed 1's CAC saved a checkpoint")
        check(os.path.exists(ckpt), "no CAC checkpoint after 150 s")
        # On an idle machine the rest of a 2000-step run takes less than the stop needs to
        # reach it, so the trainings are frozen first: the SIGTERM the sweep's stop sends
        # them waits until they are let go, after the sweep has exited.
        frozen = processes_in(work)
        for pid in frozen:
            signal_quietly(pid, signal.SIGSTOP)
        proc.send_signal(signal.SIGTERM)
        try:
            rc = proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise Failure("the sweep did not stop within 60 s of SIGTERM")
        finally:
            for pid in frozen:
                signal_quietly(pid, signal.SIGCONT)
    check(rc == 130, "a stopped sweep exits 130, not %d" % rc)
    left = []
    for _ in range(50):  # the nanny kills its workers; their table2 get SIGTERM
        left = processes_in(work)
        if not left:
            break
        time.sleep(0.2)
    check(not left, "table2 processes left running after the sweep stopped: %s" % left)
    check(not os.path.exists(os.path.join(work, "seed-1", "cac.result")),
          "seed 1's CAC finished before the stop; the test could not stop it")
    print("stopped after %.0f s" % (time.time() - t0), flush=True)

    # 2. The same command: continues and finishes.
    t1 = time.time()
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    check(r.returncode == 0, "the resumed sweep failed (%d):\n%s" % (r.returncode, r.stdout))
    print("resumed and finished in %.0f s" % (time.time() - t1), flush=True)
    check("[seed 1] cac: resumed" in r.stdout, "seed 1's CAC did not resume:\n" + r.stdout)
    with open(os.path.join(work, "seed-1", "cac.log")) as f:
        check("[cac] resuming from %s at 1000 steps" % os.path.join(work, "seed-1", "cac.ckpt.cac")
              in f.read(), "seed 1's CAC log has no resume at 1000 steps")
    for s in SEEDS:
        for v in VARIANTS:
            base = os.path.join(work, "seed-%d" % s, v)
            for ext in (".result", ".final.cac", ".log"):
                check(os.path.exists(base + ext), "%s%s is missing" % (base, ext))
            f = read_fields(base + ".result")
            check(len(f) == 14 and f[13] == "",
                  "%s.result: %d fields, not 14 (no selection, the default environment)"
                  % (base, len(f)))
            check(f[0] == v and int(f[2]) == STEPS and int(f[3]) == s and f[4] == "1001" and
                  int(f[5]) == EPISODES, "%s.result: %s" % (base, f))
            success, collision, safe = float(f[6]), float(f[7]), float(f[8])
            for x in (success, collision, safe):
                check(0 <= x <= 1, "%s.result: a rate outside [0, 1]: %s" % (base, f))
                check(abs(x * EPISODES - round(x * EPISODES)) < 1e-3,
                      "%s.result: %r is not a count over %d episodes" % (base, x, EPISODES))
            check(success + collision <= 1 + 1e-9, "%s.result: success + collision > 1" % base)
            check(float(f[10]) > 0 and float(f[12]) >= 0, "%s.result: no episode length" % base)
    if beside(table2, "auv_reactive"):
        with open(os.path.join(work, "reactive.txt")) as f:
            check("%d episodes of seed 1001: success" % EPISODES in f.read(), "reactive.txt")
    if beside(table2, "shield_auv"):
        with open(os.path.join(work, "pursuit.txt")) as f:
            check("unshielded: success" in f.read(), "pursuit.txt")
    # The dependency: within a run, a stage-2 task starts after its seed's stage 1 ended.
    rows = task_rows(work)
    for run in {x["run"] for x in rows}:
        mine = [x for x in rows if x["run"] == run]
        for s in SEEDS:
            s1 = [x for x in mine if x["seed"] == str(s) and x["variant"] == "stage1"]
            for x in mine:
                if x["seed"] == str(s) and x["variant"] in ("cac", "unrestricted") and s1:
                    check(float(x["start"]) >= float(s1[0]["end"]),
                          "seed %d's %s started before its stage 1 ended" % (s, x["variant"]))
    workers = {x["worker"] for x in rows if x["worker"].startswith("tcp://")}
    check(len(workers) >= 2, "the tasks ran on %d workers, not 2" % len(workers))

    # 3. Once more: nothing to do.
    before = snapshot(work)
    results = {p: open(p).read() for p in glob.glob(os.path.join(work, "seed-*", "*.result"))}
    t2 = time.time()
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    check(r.returncode == 0, "the third sweep failed:\n" + r.stdout)
    print("the rerun took %.0f s" % (time.time() - t2), flush=True)
    for s in SEEDS:
        for v in VARIANTS:
            check("[seed %d] %s: already done" % (s, v) in r.stdout,
                  "seed %d's %s was not already done:\n%s" % (s, v, r.stdout))
            with open(os.path.join(work, "seed-%d" % s, v + ".log")) as f:
                last = f.read().rsplit("\n# ", 1)[-1]
            check("[%s] already done" % v in last, "seed %d's %s log: %s" % (s, v, last))
    check(snapshot(work) == before, "the rerun changed files")
    check(all(open(p).read() == t for p, t in results.items()), "a result changed")
    return work


def run_seeds(*args, stderr=subprocess.STDOUT):
    """table2_seeds.py with args; its stdout (and, by default, stderr) as text."""
    return subprocess.run([sys.executable, SEEDS_PY] + list(args), stdout=subprocess.PIPE,
                          stderr=stderr, text=True)


def write_result(d, seed, variant, line, legacy=False):
    """A table2 result line as DIR/seed-S/V.result. A line given without its environment field
    gets the default environment's (empty), unless legacy: a line of an older runner."""
    os.makedirs(os.path.join(d, "seed-%d" % seed), exist_ok=True)
    if not legacy and line.count(",") + 1 in (13, 20):
        line += ","
    with open(os.path.join(d, "seed-%d" % seed, variant + ".result"), "w") as f:
        f.write(line + "\n")


def write_stage1(d, seed):
    """The hand-written folders' stage 1 of a seed: 7000 steps, 50% / 40%."""
    write_result(d, seed, "stage1", "stage1,stage 1 only,7000,%d,1001,100,0.5000,0.4000,0.3000,"
                 "300.0,310.0,0.6000,10" % seed)


def check_aggregate_on_sweep(work):
    """table2_seeds.py on the sweep's own result lines against the arithmetic done here."""
    out = os.path.join(work, "agg")
    r = run_seeds("--dir", work, "--out", out)
    check(r.returncode == 0, "table2_seeds.py failed:\n" + r.stdout)
    with open(out + ".csv") as f:
        rows = {x["variant"]: x for x in csv.DictReader(f)}
    for v in VARIANTS:
        fields = [read_fields(os.path.join(work, "seed-%d" % s, v + ".result")) for s in SEEDS]
        row = rows[v]
        check(row["n_seeds"] == "2" and row["seeds"] == "1 2", "%s: seeds %s" % (v, row["seeds"]))
        check(row["steps"] == str(STEPS) and row["steps_per_update"] == "4" and
              row["gradient_steps"] == str(STEPS // 4), "%s: budget %s" % (v, row))
        close(float(row["t_quantile"]), T975[1], 1e-4, v + " t quantile")
        for name, col in (("success", 6), ("collision", 7)):
            mean, half = hand_interval([float(f[col]) for f in fields], T975[1])
            close(float(row[name + "_mean"]), mean, 6e-5, "%s %s mean" % (v, name))
            close(float(row[name + "_half"]), half, 2e-4, "%s %s half-width" % (v, name))
            close(float(row[name + "_low"]), mean - half, 2e-4, "%s %s low" % (v, name))
            close(float(row[name + "_high"]), mean + half, 2e-4, "%s %s high" % (v, name))
    with open(out + ".md") as f:
        md = f.read()
    for label in ("| CAC |", "| unrestricted |", "| stage 1 only |", "| T-O(0.5) |",
                  "| T-O(0.25) |"):
        check(label in md, "no %s row in the Markdown" % label)
    check("86% / 11% / 625" in md and "Student t" in md, "the paper's row or the method")
    with open(out + "_per_seed.csv") as f:
        check(len(list(csv.DictReader(f))) == len(SEEDS) * len(VARIANTS), "per-seed rows")


def check_aggregate_by_hand(work):
    """Hand-written result lines with known answers: three seeds, the 20-field form."""
    d = os.path.join(work, "hand")
    shutil.rmtree(d, ignore_errors=True)
    lines = {1: "cac,CAC,5000,1,1001,100,0.8000,0.1500,0.5000,250.0,260.0,0.5000,10,"
                "2001,100,4000,0.8200,0.1400,0.5000,251.0",
             2: "cac,CAC,5000,2,1001,100,0.7000,0.2500,0.4000,270.0,280.0,0.5000,10,"
                "2001,100,3000,0.7200,0.2400,0.4000,265.0",
             3: "cac,CAC,5000,3,1001,100,0.9000,0.1000,0.6000,230.0,240.0,0.5000,10,"
                "2001,100,5000,0.9100,0.0900,0.6000,229.0"}
    for s, line in lines.items():
        write_result(d, s, "cac", line)
        write_stage1(d, s)
    # Ours beside the paper's: after CAC, continuing seed 1's stage 1.
    write_result(d, 1, "cac_anchor", "cac_anchor,CAC + anchor 10,5000,1,1001,100,0.8500,0.1200,"
                 "0.5000,250.0,260.0,0.5000,10")
    write_result(d, 1, "cac_gate", "cac_gate,CAC + gate,5000,1,1001,100,0.8800,0.1100,0.5000,"
                 "250.0,260.0,0.5000,10")
    write_result(d, 1, "cac_floor", "cac_floor,CAC + gate + floor,5000,1,1001,100,0.9000,0.1000,"
                 "0.5000,250.0,260.0,0.5000,10")
    write_result(d, 1, "cac_halve", "cac_halve,CAC + gate + halving,5000,1,1001,100,0.8700,"
                 "0.1300,0.5000,250.0,260.0,0.5000,10")
    with open(os.path.join(d, "reactive.txt"), "w") as f:
        f.write("auv_reactive (goal gain 1.00, beam gain 1.00, near 2.00 m), 100 episodes of "
                "seed 1001: success 82%  collision 18%  time limit 0%  mean successful length "
                "277\n")
    with open(os.path.join(d, "pursuit.txt"), "w") as f:
        f.write("# a line of the sweep's\npursuit on 100 auv_pool layouts (seed 1001):\n"
                "  unshielded: success 32.0%  collision 68.0%\n"
                "  shielded:   success 54.0%  collision 45.0%  (the shield changed 47.6% of "
                "the commands)\n")
    r = run_seeds("--dir", d, "--quiet")
    check(r.returncode == 0, "table2_seeds.py failed:\n" + r.stdout)
    with open(os.path.join(d, "table2_seeds.csv")) as f:
        rows = {x["variant"]: x for x in csv.DictReader(f)}
    cac = rows["cac"]
    # success 0.8, 0.7, 0.9: mean 0.8, s = 0.1, half = 4.3027 * 0.1 / sqrt(3) = 0.24841.
    close(float(cac["success_mean"]), 0.8, 1e-9, "success mean")
    close(float(cac["success_sd"]), 0.1, 1e-4, "success sd")
    close(float(cac["success_half"]), 0.24841, 1e-4, "success half-width")
    # collision 0.15, 0.25, 0.10: mean 0.16667, s = sqrt((0.0001/36*... ) written out:
    # deviations -1/60, 5/60, -4/60; s^2 = (1 + 25 + 16) / 3600 / 2 = 42/7200.
    s = math.sqrt(42 / 7200)
    close(float(cac["collision_mean"]), 0.5 / 3, 1e-4, "collision mean")
    close(float(cac["collision_half"]), T975[2] * s / math.sqrt(3), 1e-4, "collision half")
    close(float(cac["selected_success_mean"]), (0.82 + 0.72 + 0.91) / 3, 1e-4, "kept success")
    close(float(cac["mean_success_length"]), 250.0, 0.05, "mean successful length")
    check(cac["stage1_steps"] == "7000" and cac["gradient_steps"] == "", "budget: %s" % cac)
    check(rows["stage1"]["n_seeds"] == "3" and rows["stage1"]["success_sd"] == "0.0000",
          "stage 1's three equal seeds")
    close(float(rows["reactive"]["success_mean"]), 0.82, 1e-9, "the reactive rule's success")
    close(float(rows["reactive"]["mean_success_length"]), 277, 1e-9, "the rule's length")
    close(float(rows["pursuit"]["collision_mean"]), 0.68, 1e-9, "pursuit's collision")
    with open(os.path.join(d, "table2_seeds.md")) as f:
        md = f.read()
    check("| CAC | 5000 env / ? grad, after stage 1's 7000 env / ? grad | 3 | 80.0% ± 24.8 |"
          in md, "the CAC row:\n" + md)
    check("1: 80 / 15, 2: 70 / 25, 3: 90 / 10" in md, "the per-seed cell:\n" + md)
    check("| reactive rule | no training | - | 82% | 18% | 277 |" in md, "the rule's row")
    check("| pursuit | no training | - | 32% | 68% |" in md, "pursuit's row")
    check(md.find("| CAC + anchor 10 | 5000 env / ? grad, after stage 1's 7000 env") >
          md.find("| CAC | 5000 env"), "the anchor's row after CAC's:\n" + md)
    check(rows["cac_anchor"]["n_seeds"] == "1", "the anchor's one seed")
    check(md.find("| CAC + gate | 5000 env / ? grad, after stage 1's 7000 env") >
          md.find("| CAC + anchor 10 | 5000 env"), "the gate's row after the anchor's:\n" + md)
    check(rows["cac_gate"]["n_seeds"] == "1" and rows["cac_gate"]["success_mean"] == "0.8800",
          "the gate's one seed: %s" % rows["cac_gate"])
    check(md.find("| CAC + gate + floor | 5000 env") > md.find("| CAC + gate | 5000 env"),
          "the floor's row after the gate's:\n" + md)
    check(rows["cac_floor"]["success_mean"] == "0.9000", "the floor's seed: %s" % rows["cac_floor"])
    check(md.find("| CAC + gate + halving | 5000 env") >
          md.find("| CAC + gate + floor | 5000 env"), "the halving's row after the floor's:\n" + md)
    check(rows["cac_halve"]["success_mean"] == "0.8700",
          "the halving's seed: %s" % rows["cac_halve"])


def check_variants_match_table2(table2):
    """The scripts' variant list (table2_variants.py) names exactly table2's variants, and
    those that continue a stage 1."""
    out = subprocess.run([table2, "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         universal_newlines=True).stdout
    # One line per variant after the heading: name, label, "stage N".
    lines = out[out.index("Variants ("):].splitlines()[1:]
    rows = [(x.split()[0], x.split()[-1]) for x in lines if x.strip()]
    named = [name for name, _ in rows]
    sys.path.insert(0, os.path.dirname(SWEEP))
    import table2_variants

    check(sorted(named) == sorted(table2_variants.NAMES),
          "table2 --help names %s, table2_variants.py %s" % (named, table2_variants.NAMES))
    after = [name for name, stage in rows if stage == "2"]
    check(sorted(after) == sorted(table2_variants.STAGE2),
          "table2 --help continues stage 1 with %s, table2_variants.py %s"
          % (after, table2_variants.STAGE2))


def check_aggregate_with_earlier(work):
    """--with: an earlier per-seed CSV fills what the folder lacks, a folder's own result line
    wins over the earlier row of its seed, variant and budget, and a line at another budget
    leaves the earlier row in its own table row."""
    hand = os.path.join(work, "hand")
    earlier = os.path.join(hand, "table2_seeds_per_seed.csv")
    d = os.path.join(work, "with")
    shutil.rmtree(d, ignore_errors=True)
    for s in (1, 2):
        # Its stage 1, as in the earlier rows: stage 2's budget names the stage 1 it continued.
        write_stage1(d, s)
    write_result(d, 2, "cac", "cac,CAC,5000,2,1001,100,0.6000,0.4000,0.4000,270.0,280.0,0.5000,10")
    write_result(d, 1, "cac",  # another budget
                 "cac,CAC,6000,1,1001,100,0.5000,0.5000,0.4000,270.0,280.0,0.5000,10")
    r = run_seeds("--dir", d, "--with", earlier, "--quiet", stderr=subprocess.PIPE)
    check(r.returncode == 0, "table2_seeds.py --with failed:\n" + r.stderr)
    check("seed 2 of cac at 5000 steps is already in the folder" in r.stderr and
          "seed 1 of cac" not in r.stderr, "--with names what it leaves out:\n" + r.stderr)
    check("cac is in rows of different budgets" in r.stderr, "the split: " + r.stderr)
    with open(os.path.join(d, "table2_seeds.csv")) as f:
        rows = [x for x in csv.DictReader(f) if x["variant"] in ("cac", "stage1")]
    cac = {x["steps"]: x for x in rows if x["variant"] == "cac"}
    close(float(cac["5000"]["success_mean"]), (0.8 + 0.6 + 0.9) / 3, 1e-4, "--with CAC mean")
    check(cac["5000"]["seeds"] == "1 2 3" and cac["6000"]["seeds"] == "1",
          "--with seeds: %s" % cac)
    check(cac["5000"]["stage1_steps"] == "7000", "--with keeps the stage-1 budget")
    check([x["n_seeds"] for x in rows if x["variant"] == "stage1"] == ["3"], "stage 1's seeds")
    # The folder's seed-2 line has no snapshot: the kept mean is of the other two.
    close(float(cac["5000"]["selected_success_mean"]), (0.82 + 0.91) / 2, 1e-4, "--with kept")
    with open(os.path.join(d, "table2_seeds.md")) as f:
        md = f.read()
    check("From `with` and the rows of `%s` it lacks" % earlier in md, "header:\n" + md)
    # From an empty folder the earlier rows come back as they were written, the same file
    # twice counting once.
    e = os.path.join(work, "with_only")
    shutil.rmtree(e, ignore_errors=True)
    os.makedirs(e)
    r = run_seeds("--dir", e, "--with", earlier, "--with", earlier, "--quiet")
    check(r.returncode == 0 and "already" not in r.stdout,
          "table2_seeds.py --with alone failed:\n" + r.stdout)
    with open(earlier) as f, open(os.path.join(e, "table2_seeds_per_seed.csv")) as g:
        check(f.read() == g.read(), "--with alone changed the per-seed rows")
    # So do the studies' kept rows (with their steps per update and stage-1 budgets).
    kept = glob.glob(os.path.join(ROOT, "docs", "experiments", "results", "*",
                                  "table2_seeds_per_seed.csv"))
    check(kept, "no kept per-seed CSVs under docs/experiments/results")
    for path in kept:
        r = run_seeds("--dir", e, "--with", path, "--quiet")
        check(r.returncode == 0, "table2_seeds.py --with %s failed:\n%s" % (path, r.stdout))
        with open(path) as f, open(os.path.join(e, "table2_seeds_per_seed.csv")) as g:
            check(f.read() == g.read(), "--with %s changed its rows" % path)


def check_paired(work):
    """--paired A,B: A's rate minus B's seed by seed, the differences' mean and interval against
    arithmetic done here; the seeds one variant lacks are named and left out; a pair that
    cannot be formed is refused with its reason and writes nothing."""
    d = os.path.join(work, "paired")
    shutil.rmtree(d, ignore_errors=True)
    rates = {"cac": {1: (0.80, 0.15), 2: (0.70, 0.25), 3: (0.90, 0.10)},
             "unrestricted": {1: (0.85, 0.15), 2: (0.72, 0.28), 3: (0.88, 0.12), 4: (0.8, 0.2)}}
    for v, by_seed in rates.items():
        for s, (succ, coll) in by_seed.items():
            write_result(d, s, v, "%s,%s,5000,%d,1001,100,%.4f,%.4f,0.5000,250.0,260.0,0.5000,10"
                         % (v, "CAC" if v == "cac" else v, s, succ, coll))
    for s in (1, 2, 3, 4):  # the stage 1 the stage-2 rows continued
        write_stage1(d, s)
    write_result(d, 1, "cac_gate", "cac_gate,CAC + gate,5000,1,1001,100,0.8,0.2,0.5,250,260,0.5,10")
    r = run_seeds("--dir", d, "--paired", "cac, unrestricted", "--paired", "cac,unrestricted",
                  "--paired", "cac_gate,cac", "--paired", "cac,stage1", "--quiet",
                  stderr=subprocess.PIPE)
    check(r.returncode == 0, "table2_seeds.py --paired failed:\n" + r.stderr)
    check(r.stderr.count("--paired cac,unrestricted: cac has no seed 4; left out") == 1,
          "the seed only one has, named once: " + r.stderr)
    with open(os.path.join(d, "table2_seeds_paired.csv")) as f:
        rows = list(csv.DictReader(f))
    check([(x["a"], x["b"], x["seeds"]) for x in rows] ==
          [("cac", "unrestricted", "1 2 3"), ("cac_gate", "cac", "1"), ("cac", "stage1", "1 2 3")],
          "paired rows: %s" % rows)
    row = rows[0]
    check((row["steps"], row["stage1_steps"], row["eval_seed"], row["episodes"]) ==
          ("5000", "7000", "1001", "100"), "the pair's budget and layouts: %s" % row)
    # A stage-2 variant minus the stage 1 it continued: what stage 2 added.
    check(rows[2]["success_diffs"] == "0.3000 0.2000 0.4000" and
          rows[2]["collision_diffs"] == "-0.2500 -0.1500 -0.3000", "CAC - stage 1: %s" % rows[2])
    close(float(row["t_quantile"]), T975[2], 1e-4, "paired t quantile")
    for name, k in (("success", 0), ("collision", 1)):
        diffs = [rates["cac"][s][k] - rates["unrestricted"][s][k] for s in (1, 2, 3)]
        mean, half = hand_interval(diffs, T975[2])
        sd = half * math.sqrt(3) / T975[2]
        close(float(row[name + "_mean"]), mean, 6e-5, "paired %s mean" % name)
        close(float(row[name + "_sd"]), sd, 6e-5, "paired %s sd" % name)
        close(float(row[name + "_half"]), half, 2e-4, "paired %s half-width" % name)
        close(float(row[name + "_low"]), mean - half, 2e-4, "paired %s low" % name)
        close(float(row[name + "_high"]), mean + half, 2e-4, "paired %s high" % name)
        got = [float(x) for x in row[name + "_diffs"].split()]
        check(len(got) == 3 and all(abs(g - w) < 6e-5 for g, w in zip(got, diffs)),
              "paired %s per seed: %s" % (name, got))
    # One common seed: its difference, no interval.
    check(rows[1]["success_diffs"] == "0.0000" and rows[1]["success_half"] == "" and
          rows[1]["collision_diffs"] == "0.0500", "the one-seed pair: %s" % rows[1])
    # success -5, -2, +2 points: mean -1.67, half 4.3027 * 3.512 / sqrt(3) = 8.72; collision
    # 0, -3, -2: mean -1.67, half 4.3027 * 1.528 / sqrt(3) = 3.80.
    with open(os.path.join(d, "table2_seeds.md")) as f:
        md = f.read()
    check("| CAC | unrestricted | 1, 2, 3 | -5.0, -2.0, +2.0 | -1.7 (-10.4 to +7.1) | "
          "+0.0, -3.0, -2.0 | -1.7 (-5.5 to +2.1) |" in md, "the paired row:\n" + md)
    check("| CAC + gate | CAC | 1 | +0.0 | +0.0 (1 seed) | +5.0 | +5.0 (1 seed) |" in md,
          "the one-seed row:\n" + md)
    # A run without --paired removes the pairs' file, which would not match its table.
    r = run_seeds("--dir", d, "--quiet")
    check(r.returncode == 0 and not os.path.exists(os.path.join(d, "table2_seeds_paired.csv")),
          "a run without --paired left the pairs' file")
    # Refused, each with its reason and nothing written.
    write_result(d, 3, "to0.5", "to0.5,T-O(0.5),5000,3,1001,50,0.8,0.2,0.3,300,310,0.6,10")
    write_result(d, 4, "cac_gate", "cac_gate,CAC + gate,6000,4,1001,100,0.8,0.2,0.5,250,260,0.5,10")
    write_result(d, 2, "to0.25", "to0.25,T-O(0.25),6000,2,1001,100,0.8,0.2,0.3,300,310,0.6,10")
    write_result(d, 4, "to0.25", "to0.25,T-O(0.25),6000,2,1001,100,0.8,0.2,0.3,300,310,0.6,10")
    # Seeds 8 and 9 have no stage 1, so these two are at to0.5's budget.
    write_result(d, 9, "cac_halve", "cac_halve,h,5000,9,1001,100,0.8,0.2,0.5,250,260,0.5,10")
    write_result(d, 8, "cac_floor", "cac_floor,f,5000,8,1001,100,0.8,0.2,0.5,250,260,0.5,10")

    def contents():
        return {os.path.join(dp, n): open(os.path.join(dp, n), "rb").read()
                for dp, _, names in os.walk(d) for n in names}

    before = contents()
    for pair, reason in (("cac,cac_anchor", "no rows of cac_anchor"),
                         ("cac_gate,cac", "cac_gate is in more than one table row"),
                         ("to0.5,cac_halve", "different evaluation layouts (to0.5: 50 episodes"),
                         ("to0.25,cac", "to0.25 has more than one result of a seed"),
                         ("cac_halve,cac_floor", "no seed has both"),
                         ("cac_halve,cac", "different budgets"),
                         ("cac", "two different variants"), ("cac,cac", "two different")):
        r = run_seeds("--dir", d, "--paired", pair, "--quiet", stderr=subprocess.PIPE)
        check(r.returncode == 2 and reason in r.stderr,
              "--paired %s: exit %d, %s" % (pair, r.returncode, r.stderr))
        check(contents() == before, "--paired %s changed files" % pair)
    # Two variants at one budget each, but not the same one.
    shutil.rmtree(os.path.join(d, "seed-4"))
    os.remove(os.path.join(d, "seed-2", "to0.25.result"))
    write_result(d, 1, "to0.25", "to0.25,T-O(0.25),6000,1,1001,100,0.8,0.2,0.3,300,310,0.6,10")
    r = run_seeds("--dir", d, "--paired", "to0.25,cac", "--quiet", stderr=subprocess.PIPE)
    check(r.returncode == 2 and "different budgets (to0.25: 6000 env" in r.stderr,
          "--paired across budgets: exit %d, %s" % (r.returncode, r.stderr))


def check_environments(work):
    """Rows of another environment (the result line's last field) make table rows of their
    own, labelled with the options; the per-seed CSV keeps them; a pair across environments
    is refused."""
    d = os.path.join(work, "envs")
    shutil.rmtree(d, ignore_errors=True)
    base = "%s,%s,5000,%d,1001,100,%.4f,%.4f,0.5000,250.0,260.0,0.5000,10"
    for s, (succ, coll) in {1: (0.8, 0.2), 2: (0.6, 0.4)}.items():
        write_stage1(d, s)
        write_result(d, s, "cac", base % ("cac", "CAC", s, succ, coll))
        write_result(d, s, "unrestricted", base % ("unrestricted", "unrestricted", s, 0.9, 0.1) +
                     ",action_repeat=10")
    write_stage1(d, 3)
    write_result(d, 3, "cac", base % ("cac", "CAC", 3, 0.7, 0.3) +
                 ",2001,100,4000,0.7200,0.2400,0.4000,265.0,action_repeat=10")
    r = run_seeds("--dir", d, "--quiet", stderr=subprocess.PIPE)
    check(r.returncode == 0, "table2_seeds.py on two environments failed:\n" + r.stderr)
    check("cac is in rows of different budgets (steps, stage 1's steps or steps per update), "
          "environments or stage-2 options" in r.stderr, "the split is not named: " + r.stderr)
    with open(os.path.join(d, "table2_seeds.csv")) as f:
        rows = [x for x in csv.DictReader(f) if x["variant"] == "cac"]
    by_env = {x["env_options"]: x for x in rows}
    check(sorted(by_env) == ["", "action_repeat=10"], "CAC's rows: %s" % rows)
    close(float(by_env[""]["success_mean"]), 0.7, 1e-9, "default-environment CAC")
    check(by_env[""]["seeds"] == "1 2" and by_env["action_repeat=10"]["seeds"] == "3",
          "seeds by environment: %s" % by_env)
    with open(os.path.join(d, "table2_seeds.md")) as f:
        md = f.read()
    check("| CAC (env: action_repeat=10) |" in md and "| CAC |" in md,
          "the labels do not tell the environments apart:\n" + md)
    per_seed = os.path.join(d, "table2_seeds_per_seed.csv")
    with open(per_seed) as f:
        envs = sorted((x["variant"], x["seed"], x["env_options"]) for x in csv.DictReader(f))
    check(envs == [("cac", "1", ""), ("cac", "2", ""), ("cac", "3", "action_repeat=10"),
                   ("stage1", "1", ""), ("stage1", "2", ""), ("stage1", "3", ""),
                   ("unrestricted", "1", "action_repeat=10"),
                   ("unrestricted", "2", "action_repeat=10")], "per-seed environments: %s" % envs)
    e = os.path.join(work, "envs_again")
    shutil.rmtree(e, ignore_errors=True)
    os.makedirs(e)
    r = run_seeds("--dir", e, "--with", per_seed, "--quiet")
    with open(per_seed) as f, open(os.path.join(e, "table2_seeds_per_seed.csv")) as g:
        check(r.returncode == 0 and f.read() == g.read(), "--with lost the environments")
    # The sweep refuses a finished result of another environment, and cannot tell for a line
    # that does not record one.
    sys.path.insert(0, os.path.dirname(SWEEP))
    import table2_sweep
    problems = table2_sweep.check_existing(d, [1, 2, 3], ["cac", "unrestricted"],
                                           lambda v: 5000, "1001", "100", "")
    check(problems == ["%s: env options 'action_repeat=10', this sweep asks ''" % p for p in (
        os.path.join(d, "seed-%d" % s, v + ".result") for s, v in
        ((1, "unrestricted"), (2, "unrestricted"), (3, "cac")))],
          "the sweep's check of environments: %s" % problems)
    # An older line without the field is of an unknown environment, unless its log names the
    # options.
    write_result(d, 1, "cac", base % ("cac", "CAC", 1, 0.8, 0.2), legacy=True)
    run_seeds("--dir", d, "--quiet")
    with open(os.path.join(d, "table2_seeds.md")) as f:
        check("| CAC (env: unknown) |" in f.read(), "an older line's environment is not unknown")
    with open(os.path.join(d, "seed-1", "cac.log"), "w") as f:
        f.write("table2 0.3.0: variant cac, ... env options 'action_repeat=5', stage-2 options ''\n")
    run_seeds("--dir", d, "--quiet")
    with open(os.path.join(d, "table2_seeds_per_seed.csv")) as f:
        cac1 = [x for x in csv.DictReader(f) if (x["variant"], x["seed"]) == ("cac", "1")]
    check([x["env_options"] for x in cac1] == ["action_repeat=5"], "from the log: %s" % cac1)
    os.remove(os.path.join(d, "seed-1", "cac.log"))
    write_result(d, 1, "cac", base % ("cac", "CAC", 1, 0.8, 0.2))
    os.remove(os.path.join(d, "seed-3", "cac.result"))
    r = run_seeds("--dir", d, "--paired", "cac,unrestricted", "--quiet", stderr=subprocess.PIPE)
    check(r.returncode == 2 and "different environments (cac: ''; unrestricted: "
          "'action_repeat=10')" in r.stderr, "--paired across environments: %s" % r.stderr)


def check_stage2_options(work):
    """Rows of a stage-2 variant run with --stage2-options (the text its log names) make table
    rows of their own, labelled with them; the per-seed CSV keeps them for --with; --paired
    picks one as VARIANT[OPTIONS] and refuses the bare name that matches two rows."""
    frozen = "restrict_critic=frozen;safety_gradient=critic"
    base = "%s,%s,5000,%d,1001,100,%.4f,%.4f,0.5000,250.0,260.0,0.5000,10"
    a, b = os.path.join(work, "s2_frozen"), os.path.join(work, "s2_default")
    for d in (a, b):
        shutil.rmtree(d, ignore_errors=True)
    rates = {1: (0.90, 0.10, 0.80, 0.20), 2: (0.85, 0.15, 0.88, 0.12), 3: (0.95, 0.05, 0.91, 0.09)}
    for s, (fs, fc, ds, dc) in rates.items():
        write_stage1(a, s)
        write_result(a, s, "cac", base % ("cac", "CAC", s, fs, fc))
        with open(os.path.join(a, "seed-%d" % s, "cac.log"), "w") as f:
            f.write("table2 0.3.0: variant cac, ... env options '', stage-2 options '%s'\n"
                    "table2 0.3.0: variant cac, ... env options '', stage-2 options '%s'\n"
                    % ("an earlier run's", frozen))
        write_stage1(b, s)
        write_result(b, s, "cac", base % ("cac", "CAC", s, ds, dc))
    r = run_seeds("--dir", a, "--quiet", stderr=subprocess.PIPE)
    check(r.returncode == 0, "table2_seeds.py on stage-2 options failed:\n" + r.stderr)
    per_seed = os.path.join(a, "table2_seeds_per_seed.csv")
    with open(per_seed) as f:
        got = sorted((x["variant"], x["seed"], x["stage2_options"]) for x in csv.DictReader(f))
    check(got == sorted([("cac", str(s), frozen) for s in rates] +
                        [("stage1", str(s), "") for s in rates]),
          "per-seed stage-2 options (the log's last run): %s" % got)
    pair = "cac[%s],cac[]" % frozen
    r = run_seeds("--dir", b, "--with", per_seed, "--paired", pair, "--quiet",
                  stderr=subprocess.PIPE)
    check(r.returncode == 0, "--paired %s failed:\n%s" % (pair, r.stderr))
    with open(os.path.join(b, "table2_seeds.csv")) as f:
        rows = {x["stage2_options"]: x for x in csv.DictReader(f) if x["variant"] == "cac"}
    check(sorted(rows) == ["", frozen], "CAC's rows: %s" % sorted(rows))
    close(float(rows[frozen]["success_mean"]), 0.9, 1e-9, "frozen CAC's mean success")
    close(float(rows[""]["collision_mean"]), 41 / 300, 1e-4, "default CAC's mean collision")
    with open(os.path.join(b, "table2_seeds.md")) as f:
        md = f.read()
    check("| CAC (stage 2: %s) |" % frozen in md and "| CAC |" in md,
          "the labels do not tell the stage-2 options apart:\n" + md)
    with open(os.path.join(b, "table2_seeds_paired.csv")) as f:
        prs = list(csv.DictReader(f))
    check(len(prs) == 1 and prs[0]["a"] == "cac[%s]" % frozen and prs[0]["b"] == "cac[]" and
          (prs[0]["stage2_options_a"], prs[0]["stage2_options_b"]) == (frozen, ""),
          "the pair's rows: %s" % prs)
    diffs = [float(x) for x in prs[0]["success_diffs"].split()]
    want = [rates[s][0] - rates[s][2] for s in (1, 2, 3)]
    check(len(diffs) == 3 and all(abs(g - w) < 6e-5 for g, w in zip(diffs, want)),
          "paired success by seed: %s, not %s" % (diffs, want))
    r = run_seeds("--dir", b, "--with", per_seed, "--paired", "cac,stage1", "--quiet",
                  stderr=subprocess.PIPE)
    check(r.returncode == 2 and "cac is in more than one table row" in r.stderr,
          "the bare name of two rows: exit %d, %s" % (r.returncode, r.stderr))
    r = run_seeds("--dir", b, "--paired", "cac,cac[]", "--quiet", stderr=subprocess.PIPE)
    check(r.returncode == 2 and "both name the same table row" in r.stderr,
          "a row paired with itself: exit %d, %s" % (r.returncode, r.stderr))
    # What says a run's options: DIR/V.stage2 first; else the log's last header of a run that
    # trained (a rerun that found the result done says nothing), read whole up to the line's
    # last quote.
    sys.path.insert(0, os.path.dirname(SEEDS_PY))
    import table2_seeds
    folder = os.path.join(a, "seed-1")
    head = "table2 0.3.0: variant cac, 5000 steps, env options '', stage-2 options '%s'\n"
    with open(os.path.join(folder, "cac.log"), "w") as f:
        f.write(head % "x='1'" + "[cac] 1000 steps\n" + head % "later" +
                "[cac] already done (cac.result)\n")
    check(table2_seeds.recorded_stage2(folder, "cac") == "x='1'",
          "from the log: %r" % table2_seeds.recorded_stage2(folder, "cac"))
    with open(os.path.join(folder, "cac.log"), "a") as f:
        f.write(head.replace("variant cac", "variant unrestricted") % "other")
    check(table2_seeds.recorded_stage2(folder, "cac") == "x='1'", "another variant's header")
    check(table2_seeds.env_from_log(folder, "cac") == "", "the environment of the run that trained")
    with open(os.path.join(folder, "cac.log"), "a") as f:
        f.write(head.replace("env options ''", "env options 'action_repeat=3'") % "x" +
                "[cac] already done (cac.result)\n")
    check(table2_seeds.env_from_log(folder, "cac") == "", "an already-done rerun's environment")
    with open(os.path.join(folder, "cac.stage2"), "w") as f:
        f.write(frozen + "\n")
    check(table2_seeds.recorded_stage2(folder, "cac") == frozen, "V.stage2 is not read first")
    check(table2_seeds.recorded_stage2(os.path.join(b, "seed-1"), "cac") is None,
          "no record is not None")
    # The sweep refuses a finished stage-2 result whose log names other options.
    import table2_sweep
    steps = lambda v: 7000 if v == "stage1" else 5000  # noqa: E731
    problems = table2_sweep.check_existing(a, [1, 2, 3], ["stage1", "cac"], steps,
                                           "1001", "100", "", "")
    check(problems == ["%s: stage-2 options '%s', this sweep asks ''" % (
        os.path.join(a, "seed-%d" % s, "cac.result"), frozen) for s in (1, 2, 3)],
          "the sweep's check of stage-2 options: %s" % problems)
    check(table2_sweep.check_existing(a, [1, 2, 3], ["stage1", "cac"], steps, "1001",
                                      "100", "", frozen) == [], "the same options refused")
    check(table2_sweep.check_existing(b, [1, 2, 3], ["cac"], lambda v: 5000, "1001", "100", "",
                                      frozen) == [], "a result without a log refused")
    check(table2_seeds.parse_pair("cac[obs_scale=1,2],unrestricted") ==
          ("cac[obs_scale=1,2]", "unrestricted"), "a comma inside the brackets")
    for bad in ("cac[x=1,unrestricted", "cac]x[,unrestricted", "cac[a][b],unrestricted"):
        try:
            table2_seeds.parse_pair(bad)
            check(False, "--paired %r was accepted" % bad)
        except Exception as e:  # argparse.ArgumentTypeError
            check("--paired" in str(e), "--paired %r: %s" % (bad, e))
    # The sweep reads its flags in either of table2's spellings, and refuses abbreviations.
    check(table2_sweep.flag_value(["--stage2-options=a=1;b=2"], "--stage2-options", "") ==
          "a=1;b=2" and table2_sweep.flag_value(["--stage2-options", "x", "--episodes", "5"],
                                                "--stage2-options", "") == "x", "flag_value")
    for bad, said in ((["--stage2", "x"], "write the flag in full (--stage2-options)"),
                      (["--seed=3"], "--seed is set by the sweep")):
        r = subprocess.run([sys.executable, SWEEP, "--dir", os.path.join(work, "s2_refused"),
                            "--"] + bad, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        check(r.returncode == 2 and said in r.stderr, "%s: exit %d, %s" % (bad, r.returncode,
                                                                           r.stderr))
        check(not os.path.exists(os.path.join(work, "s2_refused")), "%s made its folder" % bad)


def run_all(table2, work):
    t0 = time.time()
    if os.access(table2, os.X_OK):
        check_variants_match_table2(table2)
    run_sweep(table2, work)
    check_aggregate_on_sweep(work)
    check_aggregate_by_hand(work)
    check_aggregate_with_earlier(work)
    check_paired(work)
    check_environments(work)
    check_stage2_options(work)
    print("test_table2_sweep: passed in %.0f s" % (time.time() - t0))


def test_table2_sweep(tmp_path):  # pytest
    import pytest

    table2 = os.environ.get("CAC_TABLE2", os.path.join(ROOT, "build", "experiments", "table2"))
    try:
        run_all(table2, str(tmp_path / "sweep"))
    except Skip as e:
        pytest.skip(str(e))


def main(argv):
    import argparse

    p = argparse.ArgumentParser()
    p.add_argument("--table2", default=os.environ.get("CAC_TABLE2"))
    p.add_argument("--work", required=True, help="a scratch folder (removed first)")
    a = p.parse_args(argv)
    try:
        run_all(os.path.abspath(a.table2 or ""), os.path.abspath(a.work))
    except Skip as e:
        print("SKIPPED: %s" % e)
        return 77
    except Failure as e:
        print("FAILED: %s" % e)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
