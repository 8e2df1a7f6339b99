#!/usr/bin/python3
"""Agents on many auv_pool layouts, paired layout by layout.

    auv_evaluate.py AGENT [AGENT ...] [--episodes N] [--seed S] [--env-options TEXT]
                    [--csv FILE] [--layouts FILE]

Every AGENT drives the same N layouts (auv_pool of seed S, deterministic actions: the
layouts cac_evaluate and table2 --eval-seed S --episodes N use). Per agent: success and
collision with 95% Wilson score intervals. Each agent after the first is also compared with
the first on the layouts where exactly one of the two collided (b: only the first, c: only
this one), with the exact two-sided McNemar p-value, 2 P(X <= min(b, c)) for X ~ Bin(b + c,
1/2), at most 1. With 100 layouts a gap of a few points is within one agent's evaluation
noise; the pairing cancels the layouts' luck, which the two agents share. --layouts writes
every agent's outcome on every layout (layout 0 is the first episode), for counts across
agents that the pairs do not give, such as the layouts on which every agent collides.

Run it through the package: CAC_LIBRARY=build/libcac.so PYTHONPATH=python.
"""

import argparse
import csv
import math
import os
import sys

import cac

COLUMNS = ["agent", "episodes", "seed", "env_options", "success", "success_low",
           "success_high", "collision", "collision_low", "collision_high", "time_limit",
           "mean_success_length", "collided_only_first", "collided_only_this", "mcnemar_p"]
LAYOUT_COLUMNS = ["agent", "layout", "goal_reached", "collided", "steps"]


def wilson(k, n, z=1.959963984540054):
    """The 95% Wilson score interval of k successes in n trials, as (low, high)."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def mcnemar_p(b, c):
    """Exact two-sided McNemar p-value of b and c discordant pairs (1 when there are none)."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2.0 ** n
    return min(1.0, 2 * tail)


def outcomes(agent, env_options, seed, episodes):
    """Per layout: (reached the goal, collided, length in steps)."""
    out = []
    with cac.Env("auv_pool", env_options or None, seed=seed) as env:
        for _ in range(episodes):
            o, _ = env.reset()
            steps = 0
            while True:
                o, _, terminated, truncated, info = env.step(agent.act(o))
                steps += 1
                if terminated or truncated:
                    break
            out.append((bool(info["goal_reached"]), bool(info["collided"]), steps))
    return out


def row(path, runs, first, a):
    n = len(runs)
    goals = [r for r in runs if r[0]]
    k_goal, k_coll = len(goals), sum(r[1] for r in runs)
    b = sum(1 for x, y in zip(first, runs) if x[1] and not y[1])
    c = sum(1 for x, y in zip(first, runs) if y[1] and not x[1])
    out = {"agent": path, "episodes": n, "seed": a.seed, "env_options": a.env_options,
           "success": k_goal / n, "collision": k_coll / n,
           "time_limit": (n - k_goal - k_coll) / n,
           "mean_success_length": sum(r[2] for r in goals) / k_goal if goals else None,
           "collided_only_first": b, "collided_only_this": c, "mcnemar_p": mcnemar_p(b, c)}
    out["success_low"], out["success_high"] = wilson(k_goal, n)
    out["collision_low"], out["collision_high"] = wilson(k_coll, n)
    return out


def fmt(v, key=""):
    """Rates to 4 decimals; the p-value to 4 significant digits (it can be 1e-30)."""
    if v is None:
        return ""
    if not isinstance(v, float):
        return v
    return "%.4g" % v if key == "mcnemar_p" else "%.4f" % v


def write_csv(path, header, rows):
    """The rows under header, through a temporary file renamed over path: a run stopped
    part way leaves the file it had, not half a table."""
    tmp = "%s.tmp.%d" % (path, os.getpid())
    try:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(header)
            w.writerows(rows)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def output_problem(path):
    """Why path cannot take a CSV (None if it can), checked before the evaluation so that a
    bad path costs nothing: its folder must exist and be writable, and an existing path
    must be a regular file (it is replaced, not written through)."""
    folder = os.path.dirname(path) or "."
    if not os.path.isdir(folder):
        return "folder '%s' does not exist" % folder
    if not os.access(folder, os.W_OK):
        return "folder '%s' is not writable" % folder
    if os.path.lexists(path) and not os.path.isfile(path):
        return "'%s' exists and is not a regular file" % path
    return None


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("agents", nargs="+", metavar="AGENT", help="agent or certificate files")
    p.add_argument("--episodes", type=int, default=1000, help="layouts (default 1000)")
    p.add_argument("--seed", type=int, default=1001, help="auv_pool seed (default 1001)")
    p.add_argument("--env-options", default="", help="auv_pool options (default none)")
    p.add_argument("--csv", help="also write the rows here")
    p.add_argument("--layouts", metavar="FILE",
                   help="also write each agent's outcome on each layout here")
    a = p.parse_args(argv)
    if a.episodes < 1:
        p.error("--episodes must be at least 1")
    for flag, path in (("--csv", a.csv), ("--layouts", a.layouts)):
        problem = path is not None and output_problem(path)
        if problem:
            p.error("%s: %s" % (flag, problem))
    if a.csv and a.layouts and os.path.abspath(a.csv) == os.path.abspath(a.layouts):
        p.error("--csv and --layouts name the same file")
    rows, first, layouts = [], None, []
    for path in a.agents:
        with cac.Agent.load(path) as agent:
            runs = outcomes(agent, a.env_options, a.seed, a.episodes)
        first = first or runs
        rows.append(row(path, runs, first, a))
        layouts += [[path, i, int(g), int(c), n] for i, (g, c, n) in enumerate(runs)]
    # The files first, so that a closed pipe on stdout does not lose them.
    if a.csv:
        write_csv(a.csv, COLUMNS, [[fmt(r[k], k) for k in COLUMNS] for r in rows])
    if a.layouts:
        write_csv(a.layouts, LAYOUT_COLUMNS, layouts)
    for i, r in enumerate(rows):
        line = "%s: success %.1f%% [%.1f, %.1f]  collision %.1f%% [%.1f, %.1f]" % (
            r["agent"], 100 * r["success"], 100 * r["success_low"], 100 * r["success_high"],
            100 * r["collision"], 100 * r["collision_low"], 100 * r["collision_high"])
        if i:
            line += "  collided only first %d, only this %d, McNemar p %.3g" % (
                r["collided_only_first"], r["collided_only_this"], r["mcnemar_p"])
        print(line)
    print("%d layouts of auv_pool seed %d%s; 95%% Wilson intervals" % (
        a.episodes, a.seed, ", env options '%s'" % a.env_options if a.env_options else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
