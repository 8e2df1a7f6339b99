#!/usr/bin/python3
"""Table II over training seeds: every DIR/seed-*/V.result line of a sweep (table2_sweep.py),
the mean success and collision per variant with a 95% interval over the seeds and the rates
of each seed, beside the reactive rule, the pursuit controller and the paper.

    table2_seeds.py --dir DIR [--with PER_SEED_CSV ...] [--paired A,B ...]
                    [--reactive FILE] [--pursuit FILE] [--out PREFIX] [--quiet]

Writes PREFIX.md, PREFIX.csv (one row per variant, budget, environment and stage-2 options,
then the rules) and PREFIX_per_seed.csv (table2.csv's columns for every seed); PREFIX
defaults to DIR/table2_seeds. The Markdown goes to stdout too. --with adds the rows of an
earlier PREFIX_per_seed.csv (a study's kept CSV, its runs' folders gone) for every seed,
variant, budget, environment and stage-2 options that DIR and the files before it have no
row of; the rows it leaves out are named on stderr. The rules come from DIR (or --reactive,
--pursuit) only.

The environment is the --env-options text that ends each result line. A line of a runner
from before it was recorded takes the text table2 printed into DIR/seed-S/V.log for the last
run that trained, else it is "unknown"; rows of different environments are different table
rows. So are rows of a stage-2 variant run with different --stage2-options:
DIR/seed-S/V.stage2, which table2 writes as a run starts, else the options of the last
header in DIR/seed-S/V.log of a run that trained, else none (as for the rows of a --with
file without the column); the label names them.

--paired A,B compares two variants seed by seed (a variant with rows of several stage-2
options is written VARIANT[OPTIONS], e.g. "cac[safety_gradient=critic],cac[]"): A's rate
minus B's on every seed both have (the seeds only one has are named on stderr), with the
mean and 95% interval of those differences, in points in a section of PREFIX.md and as
fractions in PREFIX_paired.csv (a run without --paired removes that file). The two variants
must each be one table row with one result per seed, in the same environment, at the same
budget (or a stage-2 variant and the stage 1 it continued) and on the same evaluation
layouts. A difference cancels the seed's luck only when the two runs share it: the same
training seed and, for two stage-2 variants, the same stage 1. A result line does not say
which stage 1 a run continued, so rows merged from several sweeps (--with) are paired only
as far as those sweeps shared their stage 1s.

The interval is Student's t over the training seeds: mean +- t(0.975, n - 1) s / sqrt(n),
with s the sample standard deviation (n - 1 in the denominator) of the n seeds' rates. Every
seed is evaluated on the same layouts (table2 --eval-seed, --episodes), so the interval
covers the spread of training, not the draw of those layouts. It is not clipped to [0, 1];
with one seed there is none.

The rules: FILE is what experiments/auv_reactive printed ("... E episodes of seed S: success X%
collision Y% ... mean successful length L") or what examples/shield_auv printed (the
"unshielded:" line is the pursuit controller alone). By default DIR/reactive.txt and
DIR/pursuit.txt, which table2_sweep.py writes, when present.
"""

import argparse
import collections
import csv
import glob
import io
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from table2_variants import NAMES as ORDER, STAGE2  # noqa: E402

# The paper's Table II: Xie, Zhao, Hu and Gao, "Certificated Actor-Critic: Hierarchical
# Reinforcement Learning with Control Barrier Functions for Safe Navigation", ICRA 2025,
# on the HoloOcean pool, 100 random episodes, each stage trained for 5 million steps. Success
# and collision in percent, length the mean length of the successful episodes; None where
# the paper gives none.
PAPER = {
    "to0.5": (48, 31, 852),
    "to0.25": (67, 33, 679),
    "stage1": (None, 18, None),
    "unrestricted": (49, 51, 616),
    "cac": (86, 11, 625),
}
PAPER_STEPS = 5000000
# table2.c's result line: the first 13 always, the next 7 with a selected snapshot, then the
# environment options (absent from the lines of runners from before they were recorded).
FIELDS = ("variant", "label", "steps", "seed", "eval_seed", "episodes", "success", "collision",
          "safe", "mean_success_length", "mean_length", "initial_certificate", "train_seconds",
          "validation_seed", "validation_episodes", "selected_step", "selected_success",
          "selected_collision", "selected_safe", "selected_mean_success_length")


# ---- Student t ----


def _t_central_mass(t, nu):
    """P(|T| <= t) for Student's t with an integer nu >= 1 degrees of freedom, in closed form
    (Abramowitz and Stegun 26.7.3 and 26.7.4)."""
    theta = math.atan(t / math.sqrt(nu))
    s, c = math.sin(theta), math.cos(theta)
    if nu % 2:  # odd: (2/pi)(theta + sin(theta)(cos + 2/3 cos^3 + ... + cos^(nu-2)))
        if nu == 1:
            return 2 * theta / math.pi
        term = total = c
        for k in range(3, nu - 1, 2):
            term *= c * c * (k - 1) / k
            total += term
        return 2 / math.pi * (theta + s * total)
    term = total = 1.0  # even: sin(theta)(1 + 1/2 cos^2 + 1.3/2.4 cos^4 + ... + cos^(nu-2))
    for k in range(2, nu - 1, 2):
        term *= c * c * (k - 1) / k
        total += term
    return s * total


def t_quantile(p, nu):
    """The p quantile (p > 0.5) of Student's t with nu degrees of freedom, by bisection."""
    if not (0.5 < p < 1) or nu < 1 or int(nu) != nu:
        raise ValueError("t_quantile(p in (0.5, 1), integer nu >= 1)")
    mass = 2 * p - 1
    lo, hi = 0.0, 1.0
    while _t_central_mass(hi, int(nu)) < mass:
        hi *= 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _t_central_mass(mid, int(nu)) < mass:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def interval(values, level=0.95):
    """n, mean, sample sd, t quantile, half-width, low, high (None where n is too small)."""
    n = len(values)
    out = {"n": n, "mean": None, "sd": None, "t": None, "half": None, "low": None, "high": None}
    if not n:
        return out
    mean = sum(values) / n
    out["mean"] = mean
    if n >= 2:
        sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
        t = t_quantile(0.5 + level / 2, n - 1)
        half = t * sd / math.sqrt(n)
        out.update(sd=sd, t=t, half=half, low=mean - half, high=mean + half)
    return out


# ---- reading ----


def parse_result(line, path):
    f = line.rstrip("\r\n").split(",")
    if len(f) not in (13, 14, 20, 21):
        raise ValueError("%s: %d fields, not a table2 result line (13, 14, 20 or 21)"
                         % (path, len(f)))
    env = f.pop() if len(f) in (14, 21) else None  # None: not recorded
    r = dict(zip(FIELDS, f))
    for k in ("steps", "seed", "eval_seed", "episodes", "validation_seed", "validation_episodes",
              "selected_step"):
        if k in r:
            r[k] = int(r[k])
    for k in FIELDS[6:13] + FIELDS[16:]:
        if k in r:
            r[k] = float(r[k])
    r["selected"] = len(f) == 20
    r["env_options"] = env
    return r


def steps_per_update(folder, variant):
    """The agent's steps_per_update, from the options text at the head of its final agent (a
    stage-2 variant keeps stage 1's), else table2's log line; None if neither says."""
    for path in (os.path.join(folder, variant + ".final.cac"),
                 os.path.join(folder, "stage1.final.cac") if variant in STAGE2 else None):
        if path and os.path.exists(path):
            with open(path, "rb") as f:
                m = re.search(rb"steps_per_update=(\d+)", f.read(1 << 16))
            if m:
                return int(m.group(1))
    log = os.path.join(folder, ("stage1" if variant in STAGE2 else variant) + ".log")
    if os.path.exists(log):
        with open(log, errors="replace") as f:
            found = re.findall(r"steps per update (\d+) \(at creation\)", f.read())
        if found:
            return int(found[-1])
    return None


UNKNOWN = "unknown"  # the CSVs' env_options of a row whose environment was not recorded


def env_text(env):
    return UNKNOWN if env is None else env


def trained_header(folder, variant):
    """The header table2 printed into DIR/V.log for the last run that trained (not a rerun
    that found the result already done), as a match with groups env and stage2; None if
    there is none."""
    log = os.path.join(folder, variant + ".log")
    if not os.path.exists(log):
        return None
    header = re.compile(r"table2 \S+: variant %s, .*env options '(?P<env>.*)', "
                        r"stage-2 options '(?P<stage2>.*)'$" % re.escape(variant))
    found, pending = None, None  # pending: a header whose next line is not read yet
    with open(log, errors="replace") as f:
        for line in f:
            line = line.rstrip("\r\n")
            if pending is not None:
                if not line.startswith("[%s] already done" % variant):
                    found = pending
                pending = None
            pending = header.match(line) or None
    return pending if pending is not None else found


def env_from_log(folder, variant):
    """The --env-options of the last run that trained, or None."""
    m = trained_header(folder, variant)
    return m.group("env") if m else None


def recorded_stage2(folder, variant):
    """The --stage2-options a stage-2 variant's run began with: DIR/V.stage2 (which table2
    writes as a run starts), else the log's header of the last run that trained; None if
    neither says."""
    path = os.path.join(folder, variant + ".stage2")
    if os.path.exists(path):
        with open(path, errors="replace") as f:
            return f.readline().rstrip("\r\n")
    m = trained_header(folder, variant)
    return m.group("stage2") if m else None


def stage2_options_of(folder, variant):
    """recorded_stage2(), with "" when nothing says (and always for the other variants)."""
    return (recorded_stage2(folder, variant) or "") if variant in STAGE2 else ""


def load(dir_):
    """Every DIR/seed-*/V.result, with the folder's seed, the agent's steps per update and (for
    stage 2) the budget of the stage 1 it continued."""
    rows = []
    for folder in sorted(glob.glob(os.path.join(dir_, "seed-*"))):
        m = re.fullmatch(r"seed-(\d+)", os.path.basename(folder))
        if not m or not os.path.isdir(folder):
            continue
        for path in sorted(glob.glob(os.path.join(folder, "*.result"))):
            with open(path) as f:
                r = parse_result(f.readline(), path)
            if r["seed"] != int(m.group(1)):
                print("table2_seeds: %s has seed %d in folder %s" % (path, r["seed"], folder),
                      file=sys.stderr)
            r["folder"] = os.path.basename(folder)
            if r["env_options"] is None:
                r["env_options"] = env_from_log(folder, r["variant"])
            r["stage2_options"] = stage2_options_of(folder, r["variant"])
            r["steps_per_update"] = steps_per_update(folder, r["variant"])
            r["stage1_steps"] = None
            if r["variant"] in STAGE2:
                s1 = os.path.join(folder, "stage1.result")
                if os.path.exists(s1):
                    with open(s1) as f:
                        r["stage1_steps"] = parse_result(f.readline(), s1)["steps"]
            rows.append(r)
    return rows


def load_per_seed(path):
    """The rows of a per_seed_csv() file, typed as load() gives them."""
    rows = []
    with open(path, newline="") as f:
        for x in csv.DictReader(f):
            missing = [k for k in ("folder",) + FIELDS[:13] if not x.get(k)]
            if missing:
                raise ValueError("%s: a row without %s" % (path, ", ".join(missing)))
            fields = [x[k] for k in FIELDS]
            fields = fields if x["selected_step"] else fields[:13]
            r = parse_result(",".join(fields), path)
            env = x.get("env_options")
            r["env_options"] = None if env is None or env == UNKNOWN else env
            r["stage2_options"] = x.get("stage2_options") or ""
            r["folder"] = x["folder"]
            r["steps_per_update"] = int(x["steps_per_update"]) if x["steps_per_update"] else None
            r["stage1_steps"] = int(x["stage1_steps"]) if x["stage1_steps"] else None
            rows.append(r)
    return rows


def merge(rows, earlier, source):
    """rows, then each earlier row (of the file `source`) whose seed, variant, budget,
    environment and stage-2 options rows lack; the ones rows already have are named on
    stderr."""
    def seed_key(r):
        return (r["seed"],) + group_key(r)

    have = {seed_key(r) for r in rows}
    out = list(rows)
    for r in earlier:
        if seed_key(r) in have:
            print("table2_seeds: %s: seed %d of %s at %d steps is already in the folder or an "
                  "earlier --with; kept that one" % (source, r["seed"], r["variant"], r["steps"]),
                  file=sys.stderr)
        else:
            out.append(r)
    return out


def parse_rule(path):
    """success, collision (fractions), mean successful length or None, episodes, seed, from
    auv_reactive's line or shield_auv's "unshielded:" line."""
    with open(path, errors="replace") as f:
        lines = [ln for ln in f if not ln.startswith("#")]
    text = "".join(lines)
    line = next((ln for ln in lines if "unshielded:" in ln), None) or next(
        (ln for ln in lines if "success" in ln and "collision" in ln), None)
    if line is None:
        raise ValueError("%s: no 'success X%% collision Y%%' line" % path)
    m = re.search(r"success ([\d.]+)%\s+collision ([\d.]+)%", line)
    if not m:
        raise ValueError("%s: cannot read %r" % (path, line.strip()))
    length = re.search(r"mean successful length ([\d.]+)", line)
    episodes = re.search(r"(\d+) episodes of seed (\d+)", text) or re.search(
        r"on (\d+) auv_pool layouts \(seed (\d+)\)", text)
    return {"success": float(m.group(1)) / 100, "collision": float(m.group(2)) / 100,
            "mean_success_length": float(length.group(1)) if length else None,
            "episodes": int(episodes.group(1)) if episodes else None,
            "eval_seed": int(episodes.group(2)) if episodes else None}


# ---- the table ----


def group_key(r):
    """What makes rows one table row: the variant, its budget, its evaluation, its environment
    and its stage-2 options."""
    return (r["variant"], r["steps"], r["stage1_steps"], r["steps_per_update"], r["eval_seed"],
            r["episodes"], r["env_options"], r["stage2_options"])


def summarize(rows):
    """One entry per variant, budget, evaluation, environment and stage-2 options, in the
    paper's order."""
    groups = {}
    for r in rows:
        groups.setdefault(group_key(r), []).append(r)
    out = []
    rank = {v: i for i, v in enumerate(ORDER)}
    for key in sorted(groups, key=lambda k: (rank.get(k[0], 99), k[0], k[1], k[2] or 0,
                                             env_text(k[6]), k[7])):
        g = sorted(groups[key], key=lambda r: r["seed"])
        v = key[0]
        sel = [r for r in g if r["selected"]]
        spu = key[3]
        e = {"variant": v, "label": g[0]["label"], "steps": key[1], "stage1_steps": key[2],
             "steps_per_update": spu, "gradient_steps": key[1] // spu if spu else None,
             "eval_seed": key[4], "episodes": key[5], "env_options": key[6],
             "stage2_options": key[7],
             "seeds": [r["seed"] for r in g],
             "rows": g,
             "success": interval([r["success"] for r in g]),
             "collision": interval([r["collision"] for r in g]),
             "length": interval([r["mean_success_length"] for r in g if r["success"] > 0]),
             "selected_success": interval([r["selected_success"] for r in sel]),
             "selected_collision": interval([r["selected_collision"] for r in sel]),
             "paper": PAPER.get(v)}
        out.append(e)
    return out


def pct(x, digits=1):
    return "n/a" if x is None else "%.*f%%" % (digits, 100 * x)


def pm(iv):
    """'79.3% +- 6.1' (the half-width in points), '79.0% (1 seed)', or 'n/a'."""
    if iv["mean"] is None:
        return "n/a"
    if iv["half"] is None:
        return "%s (1 seed)" % pct(iv["mean"])
    return "%s ± %.1f" % (pct(iv["mean"]), 100 * iv["half"])


def budget(e):
    spu = e["steps_per_update"]

    def one(n):
        return "%d env / %s grad" % (n, "%d" % (n // spu) if spu else "?")

    s = one(e["steps"])
    if e["stage1_steps"] is not None:
        s += ", after stage 1's " + one(e["stage1_steps"])
    return s


def row_label(e):
    """The variant's label, with its environment options when it has any (or "unknown") and
    its stage-2 options when it has any."""
    return (e["label"] +
            (" (env: %s)" % env_text(e["env_options"]) if e["env_options"] != "" else "") +
            (" (stage 2: %s)" % e["stage2_options"] if e["stage2_options"] else ""))


def layouts(e):
    return "%d episodes of seed %d" % (e["episodes"], e["eval_seed"])


def paper_cell(p):
    if p is None:
        return "not in the paper"
    f = lambda x, u: "n/a" if x is None else "%d%s" % (x, u)  # noqa: E731
    return "%s / %s / %s" % (f(p[0], "%"), f(p[1], "%"), f(p[2], ""))


def markdown(folder_name, summary, rules, earlier=()):
    """The table, headed by the sweep folder's name and the --with files as given."""
    out = io.StringIO()
    w = out.write
    seeds = sorted({s for e in summary for s in e["seeds"]})
    evals = sorted({(e["eval_seed"], e["episodes"]) for e in summary})
    w("# Table II over training seeds\n\n")
    w("From `%s`%s: %d training seed%s (%s); evaluation on %s, the same layouts for every "
      "seed and rule.\n" % (folder_name, "".join(" and the rows of `%s` it lacks" % p
                                          for p in earlier), len(seeds),
                            "" if len(seeds) == 1 else "s", ", ".join(map(str, seeds)),
                            "; ".join("%d episodes of seed %d" % (n, s) for s, n in evals)))
    w("Success and collision: mean over the seeds ± the half-width of a 95%% Student t "
      "interval over them (t(0.975, n-1) s / sqrt(n), s the seeds' sample standard "
      "deviation; in percentage points, not clipped to [0, 100]). The interval is over "
      "training seeds on fixed evaluation layouts. Budgets: environment steps and gradient "
      "steps per stage. Paper: Xie et al., ICRA 2025, Table II (%dM steps per stage, 100 "
      "random episodes): success / collision / length.\n\n" % (PAPER_STEPS // 1000000))
    w("| variant | budget per stage | seeds | success | collision | successful length | "
      "per seed: success / collision | kept snapshot success | kept snapshot collision | "
      "paper: success / collision / length |\n")
    w("|---|---|---|---|---|---|---|---|---|---|\n")
    for e in summary:
        per = ", ".join("%d: %.0f / %.0f" % (r["seed"], 100 * r["success"], 100 * r["collision"])
                        for r in e["rows"])
        ln = e["length"]
        length = "n/a" if ln["mean"] is None else "%.0f (%d seed%s)" % (
            ln["mean"], ln["n"], "" if ln["n"] == 1 else "s")
        w("| %s | %s | %d | %s | %s | %s | %s | %s | %s | %s |\n" % (
            row_label(e), budget(e), len(e["rows"]), pm(e["success"]), pm(e["collision"]), length,
            per, pm(e["selected_success"]), pm(e["selected_collision"]), paper_cell(e["paper"])))
    for name, r in rules:
        length = "n/a" if r["mean_success_length"] is None else "%.0f" % r["mean_success_length"]
        w("| %s | no training | - | %s | %s | %s | - | - | - | - |\n" % (
            name, pct(r["success"], 0), pct(r["collision"], 0), length))
    for name, r in rules:
        if r["eval_seed"] is not None and (r["eval_seed"], r["episodes"]) not in evals:
            w("\nNote: %s ran on %d episodes of seed %d, not the variants' layouts.\n"
              % (name, r["episodes"], r["eval_seed"]))
    return out.getvalue()


def f4(x):
    return "" if x is None else "%.4f" % x


SUMMARY_COLUMNS = ["variant", "label", "steps", "stage1_steps", "steps_per_update",
                   "gradient_steps", "eval_seed", "episodes", "n_seeds", "seeds", "t_quantile"]
for _k in ("success", "collision"):
    SUMMARY_COLUMNS += [_k + "_mean", _k + "_sd", _k + "_half", _k + "_low", _k + "_high"]
SUMMARY_COLUMNS += ["mean_success_length", "length_seeds", "selected_seeds",
                    "selected_success_mean", "selected_success_half", "selected_collision_mean",
                    "selected_collision_half", "paper_success", "paper_collision", "paper_length",
                    "paper_steps", "env_options", "stage2_options"]


def summary_csv(summary, rules):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS)
    for e in summary:
        s, c = e["success"], e["collision"]
        p = e["paper"] or (None, None, None)
        row = [e["variant"], e["label"], e["steps"], e["stage1_steps"] or "",
               e["steps_per_update"] or "", e["gradient_steps"] or "", e["eval_seed"],
               e["episodes"], len(e["rows"]), " ".join(map(str, e["seeds"])), f4(s["t"])]
        for iv in (s, c):
            row += [f4(iv["mean"]), f4(iv["sd"]), f4(iv["half"]), f4(iv["low"]), f4(iv["high"])]
        row += ["" if e["length"]["mean"] is None else "%.1f" % e["length"]["mean"],
                e["length"]["n"], e["selected_success"]["n"],
                f4(e["selected_success"]["mean"]), f4(e["selected_success"]["half"]),
                f4(e["selected_collision"]["mean"]), f4(e["selected_collision"]["half"]),
                f4(None if p[0] is None else p[0] / 100), f4(None if p[1] is None else p[1] / 100),
                "" if p[2] is None else p[2], PAPER_STEPS if e["paper"] else "",
                env_text(e["env_options"]), e["stage2_options"]]
        w.writerow(row)
    for name, r in rules:
        row = {k: "" for k in SUMMARY_COLUMNS}
        row.update(variant=name.split()[0], label=name, eval_seed=r["eval_seed"] or "",
                   episodes=r["episodes"] or "", n_seeds=0, success_mean=f4(r["success"]),
                   collision_mean=f4(r["collision"]),
                   mean_success_length="" if r["mean_success_length"] is None
                   else "%.1f" % r["mean_success_length"])
        w.writerow([row[k] for k in SUMMARY_COLUMNS])
    return out.getvalue()


def per_seed_csv(rows):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["folder"] + list(FIELDS) +
               ["steps_per_update", "gradient_steps", "stage1_steps", "env_options",
                "stage2_options"])
    rank = {v: i for i, v in enumerate(ORDER)}
    for r in sorted(rows, key=lambda r: (rank.get(r["variant"], 99), r["seed"])):
        vals = []
        for k in FIELDS:
            v = r.get(k, "")
            vals.append(("%.4f" % v if k not in ("mean_success_length", "mean_length",
                                                   "train_seconds", "selected_mean_success_length")
                         else "%.1f" % v) if isinstance(v, float) else v)
        spu = r["steps_per_update"]
        w.writerow([r["folder"]] + vals + [spu or "", r["steps"] // spu if spu else "",
                                           r["stage1_steps"] or "", env_text(r["env_options"]),
                                           r["stage2_options"]])
    return out.getvalue()


# ---- pairs ----


def parse_pair(text):
    """'A,B' as (A, B): two different variants, each VARIANT or VARIANT[STAGE-2 OPTIONS] (the
    commas inside brackets are the options')."""
    names, depth, part = [], 0, ""
    for ch in text:
        depth += (ch == "[") - (ch == "]")
        if ch == "," and depth == 0:
            names.append(part.strip())
            part = ""
        else:
            part += ch
    names.append(part.strip())
    if len(names) != 2 or not all(names) or names[0] == names[1] or depth != 0:
        raise argparse.ArgumentTypeError("--paired needs two different variants as A,B, not %r"
                                         % text)
    for n in names:
        if not re.fullmatch(r"[^\[\]]+(\[[^\[\]]*\])?", n):
            raise argparse.ArgumentTypeError("--paired %s: %r is not VARIANT or "
                                             "VARIANT[OPTIONS]" % (text, n))
    return tuple(names)


def split_variant(name):
    """'cac[x=1]' as ('cac', 'x=1'); 'cac' as ('cac', None): any stage-2 options."""
    m = re.fullmatch(r"([^\[]+)\[(.*)\]", name)
    return (m.group(1), m.group(2)) if m else (name, None)


def same_budget(ea, eb):
    """Two table rows at one budget, or a stage-2 row and the stage 1 it continued (stage 2
    minus stage 1: what stage 2 added)."""
    keys = ("steps", "stage1_steps", "steps_per_update")
    if all(ea[k] == eb[k] for k in keys):
        return True
    s1, s2 = (ea, eb) if ea["variant"] == "stage1" else (eb, ea)
    return (s1["variant"] == "stage1" and s2["variant"] in STAGE2 and
            s2["stage1_steps"] == s1["steps"] and s2["steps_per_update"] == s1["steps_per_update"])


def paired(summary, a, b):
    """A - B seed by seed on the seeds both have, from summarize()'s entries: the differences
    of success and collision (fractions) and their intervals. a and b are VARIANT or
    VARIANT[STAGE-2 OPTIONS] (parse_pair). ValueError unless each names one table row, not
    the same one, with one result per seed, and the two rows share the environment, the
    budget (or one is the stage 1 the other continued) and the evaluation layouts; their
    stage-2 options may differ."""
    entry = {}
    for v in (a, b):
        name, options = split_variant(v)
        es = [e for e in summary if e["variant"] == name and
              (options is None or e["stage2_options"] == options)]
        if not es:
            raise ValueError("--paired %s,%s: no rows of %s" % (a, b, v))
        if len(es) > 1:
            raise ValueError("--paired %s,%s: %s is in more than one table row (its budgets, "
                             "environments, stage-2 options or evaluation layouts differ)"
                             % (a, b, v))
        if len(es[0]["seeds"]) != len(set(es[0]["seeds"])):
            raise ValueError("--paired %s,%s: %s has more than one result of a seed"
                             % (a, b, v))
        entry[v] = es[0]
    ea, eb = entry[a], entry[b]
    if ea is eb:
        raise ValueError("--paired %s,%s: both name the same table row" % (a, b))
    if ea["env_options"] != eb["env_options"]:
        raise ValueError("--paired %s,%s: different environments (%s: %r; %s: %r)"
                         % (a, b, a, env_text(ea["env_options"]), b, env_text(eb["env_options"])))
    if not same_budget(ea, eb):
        raise ValueError("--paired %s,%s: different budgets (%s: %s; %s: %s)"
                         % (a, b, a, budget(ea), b, budget(eb)))
    if (ea["eval_seed"], ea["episodes"]) != (eb["eval_seed"], eb["episodes"]):
        raise ValueError("--paired %s,%s: different evaluation layouts (%s: %s; %s: %s)"
                         % (a, b, a, layouts(ea), b, layouts(eb)))
    of = {v: {r["seed"]: r for r in entry[v]["rows"]} for v in (a, b)}
    seeds = sorted(set(of[a]) & set(of[b]))
    for v, other in ((a, b), (b, a)):
        alone = sorted(set(of[v]) - set(of[other]))
        if alone:
            print("table2_seeds: --paired %s,%s: %s has no seed %s; left out"
                  % (a, b, other, ", ".join(map(str, alone))), file=sys.stderr)
    if not seeds:
        raise ValueError("--paired %s,%s: no seed has both" % (a, b))
    out = {"a": a, "b": b, "label_a": row_label(ea), "label_b": row_label(eb), "seeds": seeds,
           "entry_a": ea, "entry_b": eb}
    for k in ("success", "collision"):
        d = [of[a][s][k] - of[b][s][k] for s in seeds]
        out[k + "_diffs"] = d
        out[k] = interval(d)
    return out


def signed_points(x):
    return "%+.1f" % (100 * x)


def paired_markdown(pairs):
    """The section of the pairs: per-seed differences, their mean and 95% interval."""
    if not pairs:
        return ""
    out = io.StringIO()
    w = out.write
    w("\n## Paired by seed\n\n")
    w("Each row: the first variant's rate minus the second's on each seed both have, in "
      "percentage points; mean and 95% Student t interval of the differences (as above, over "
      "the seeds, on the same layouts, at the same budget, in the same environment).\n\n")
    w("| first | minus | seeds | success: per seed | success: mean (95% interval) | "
      "collision: per seed | collision: mean (95% interval) |\n")
    w("|---|---|---|---|---|---|---|\n")
    for p in pairs:
        cells = []
        for k in ("success", "collision"):
            iv = p[k]
            cells.append(", ".join(signed_points(d) for d in p[k + "_diffs"]))
            cells.append("%s (1 seed)" % signed_points(iv["mean"]) if iv["half"] is None else
                         "%s (%s to %s)" % (signed_points(iv["mean"]), signed_points(iv["low"]),
                                            signed_points(iv["high"])))
        w("| %s | %s | %s | %s |\n" % (p["label_a"], p["label_b"],
                                        ", ".join(map(str, p["seeds"])), " | ".join(cells)))
    return out.getvalue()


PAIRED_COLUMNS = ["a", "b", "label_a", "label_b", "steps", "stage1_steps", "steps_per_update",
                  "eval_seed", "episodes", "env_options", "n_seeds", "seeds", "t_quantile"]
for _k in ("success", "collision"):
    PAIRED_COLUMNS += [_k + "_diffs", _k + "_mean", _k + "_sd", _k + "_half", _k + "_low",
                       _k + "_high"]
PAIRED_COLUMNS += ["stage2_options_a", "stage2_options_b"]


def paired_csv(pairs):
    """One row per pair; differences as fractions, as in PREFIX.csv."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(PAIRED_COLUMNS)
    for p in pairs:
        e = p["entry_a"]
        row = [p["a"], p["b"], p["label_a"], p["label_b"], e["steps"], e["stage1_steps"] or "",
               e["steps_per_update"] or "", e["eval_seed"], e["episodes"],
               env_text(e["env_options"]), len(p["seeds"]),
               " ".join(map(str, p["seeds"])), f4(p["success"]["t"])]
        for k in ("success", "collision"):
            iv = p[k]
            row += [" ".join(f4(d) for d in p[k + "_diffs"]), f4(iv["mean"]), f4(iv["sd"]),
                    f4(iv["half"]), f4(iv["low"]), f4(iv["high"])]
        w.writerow(row + [p["entry_a"]["stage2_options"], p["entry_b"]["stage2_options"]])
    return out.getvalue()


def write_atomic(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dir", required=True, help="a sweep's folder (DIR/seed-S/V.result)")
    p.add_argument("--with", dest="earlier", action="append", default=[],
                   metavar="PER_SEED_CSV",
                   help="an earlier table2_seeds_per_seed.csv whose rows fill the seeds and "
                   "variants DIR lacks (repeatable)")
    p.add_argument("--paired", action="append", default=[], type=parse_pair, metavar="A,B",
                   help="variant A minus variant B seed by seed, with the differences' mean "
                   "and 95%% interval (repeatable)")
    p.add_argument("--reactive", default=None,
                   help="auv_reactive's output (default DIR/reactive.txt if present)")
    p.add_argument("--pursuit", default=None,
                   help="shield_auv's output (default DIR/pursuit.txt if present)")
    p.add_argument("--out", default=None, help="output prefix (default DIR/table2_seeds)")
    p.add_argument("--quiet", action="store_true", help="do not print the table")
    a = p.parse_args(argv)
    dir_ = os.path.abspath(a.dir)
    rows = load(dir_)
    earlier, read = [], set()  # as typed, each file once
    for path in a.earlier:
        if os.path.abspath(path) not in read:
            read.add(os.path.abspath(path))
            earlier.append(path)
            rows = merge(rows, load_per_seed(path), path)
    if not rows:
        print("table2_seeds: no DIR/seed-*/*.result in %s%s" %
              (dir_, "".join(", no rows in %s" % p for p in earlier)), file=sys.stderr)
        return 1
    rules = []
    for name, given, default in (("reactive rule", a.reactive, "reactive.txt"),
                                 ("pursuit", a.pursuit, "pursuit.txt")):
        path = given or os.path.join(dir_, default)
        if given or os.path.exists(path):
            rules.append((name, parse_rule(path)))
    summary = summarize(rows)
    try:
        pairs = [paired(summary, x, y) for x, y in dict.fromkeys(a.paired)]
    except ValueError as e:
        print("table2_seeds: %s" % e, file=sys.stderr)
        return 2
    rows_of = collections.Counter(e["variant"] for e in summary)
    for v in sorted(v for v, n in rows_of.items() if n > 1):
        print("table2_seeds: %s is in rows of different budgets (steps, stage 1's steps or "
              "steps per update), environments or stage-2 options; a stage-2 folder without "
              "its stage1.result has no stage-1 budget" % v, file=sys.stderr)
    prefix = a.out or os.path.join(dir_, "table2_seeds")
    md = markdown(os.path.basename(dir_), summary, rules, earlier) + paired_markdown(pairs)
    write_atomic(prefix + ".md", md)
    write_atomic(prefix + ".csv", summary_csv(summary, rules))
    write_atomic(prefix + "_per_seed.csv", per_seed_csv(rows))
    if pairs:
        write_atomic(prefix + "_paired.csv", paired_csv(pairs))
    elif os.path.exists(prefix + "_paired.csv"):
        os.remove(prefix + "_paired.csv")  # it would not match PREFIX.md any more
    if not a.quiet:
        sys.stdout.write(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
