#!/usr/bin/python3
"""experiments/auv_evaluate.py through the package, on the shipped stage-1 agent
(models/auv_pool.cac):

1. Its rates and mean successful length are cac_evaluate's on the same layouts (the tool
   steps the environment itself, layout by layout).
2. The agent against itself: no layout where only one collided, McNemar p = 1; against an
   untrained agent the discordant counts give the difference of the collision rates.
3. The Wilson interval and the exact McNemar p-value against published values and a count
   by hand.
4. --layouts: one row per agent and layout, whose counts are the summary's rates and
   discordant pairs, in the order of the episodes (a shorter run's rows are its first);
   an output path that cannot be written is refused before anything runs.

    CAC_LIBRARY=build/libcac.so PYTHONPATH=python test_auv_evaluate.py
"""

import csv
import importlib.util
import math
import os
import sys
import tempfile

import cac

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MODEL = os.path.join(ROOT, "models", "auv_pool.cac")
spec = importlib.util.spec_from_file_location(
    "auv_evaluate", os.path.join(ROOT, "experiments", "auv_evaluate.py"))
tool = importlib.util.module_from_spec(spec)
spec.loader.exec_module(tool)
EPISODES, SEED = 30, 5


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def check_layouts(layouts, rows):
    """The per-layout file against the summary rows of the same run."""
    assert len(layouts) == EPISODES * len(rows), len(layouts)
    by_agent = [layouts[i * EPISODES:(i + 1) * EPISODES] for i in range(len(rows))]
    for runs, r in zip(by_agent, rows):
        assert [x["agent"] for x in runs] == [r["agent"]] * EPISODES
        assert [int(x["layout"]) for x in runs] == list(range(EPISODES))
        goals = [x for x in runs if x["goal_reached"] == "1"]
        collided = [x["collided"] == "1" for x in runs]
        assert abs(len(goals) / EPISODES - float(r["success"])) < 1e-4, r
        assert abs(sum(collided) / EPISODES - float(r["collision"])) < 1e-4, r
        if goals:
            mean = sum(int(x["steps"]) for x in goals) / len(goals)
            assert abs(mean - float(r["mean_success_length"])) < 1e-3, (mean, r)
    first = [x["collided"] == "1" for x in by_agent[0]]
    for runs, r in zip(by_agent, rows):
        this = [x["collided"] == "1" for x in runs]
        assert sum(f and not t for f, t in zip(first, this)) == int(r["collided_only_first"])
        assert sum(t and not f for f, t in zip(first, this)) == int(r["collided_only_this"])


def check_refusals(work, kept):
    """Paths that cannot take a CSV end the tool before it evaluates, leaving kept as it was."""
    before = open(kept).read()
    for args in (["--layouts", os.path.join(work, "missing", "x.csv")],
                 ["--csv", work],
                 ["--csv", kept, "--layouts", kept]):
        try:
            tool.main([MODEL, "--episodes", "1"] + args)
        except SystemExit as e:
            assert e.code == 2, (args, e.code)
        else:
            raise AssertionError("accepted %s" % args)
    assert open(kept).read() == before


def main():
    with tempfile.TemporaryDirectory() as work:
        fresh = os.path.join(work, "fresh.cac")
        with cac.Agent(17, 1, "actor_hidden=16,16;critic_hidden=16,16", seed=9) as a:
            a.save(fresh)
        out = os.path.join(work, "rows.csv")
        per_layout = os.path.join(work, "layouts.csv")
        assert tool.main([MODEL, MODEL, fresh, "--episodes", str(EPISODES), "--seed", str(SEED),
                          "--csv", out, "--layouts", per_layout]) == 0
        assert sorted(os.listdir(work)) == ["fresh.cac", "layouts.csv", "rows.csv"]  # no tmp
        rows = read_rows(out)
        layouts = read_rows(per_layout)
        check_layouts(layouts, rows)
        short = os.path.join(work, "short.csv")
        assert tool.main([MODEL, "--episodes", "3", "--seed", str(SEED), "--layouts", short]) == 0
        assert read_rows(short) == layouts[:3], (read_rows(short), layouts[:3])
        check_refusals(work, out)
        assert [r["agent"] for r in rows] == [MODEL, MODEL, fresh], rows
        for r, path in zip(rows, (MODEL, MODEL, fresh)):
            with cac.Agent.load(path) as agent, cac.Env("auv_pool", seed=SEED) as env:
                ref = agent.evaluate(env, EPISODES)
            assert abs(float(r["success"]) - ref["goal_rate"]) < 1e-4, (r, ref)
            assert abs(float(r["collision"]) - ref["collision_rate"]) < 1e-4, (r, ref)
            if ref["goal_rate"] > 0:
                assert abs(float(r["mean_success_length"]) - ref["mean_success_length"]) < 1e-3
        same = rows[1]
        assert same["collided_only_first"] == "0" and same["collided_only_this"] == "0", same
        assert float(same["mcnemar_p"]) == 1.0, same
        other = rows[2]
        b, c = int(other["collided_only_first"]), int(other["collided_only_this"])
        assert b + c > 0, other
        diff = float(rows[0]["collision"]) - float(other["collision"])
        assert abs(diff - (b - c) / EPISODES) < 1e-4, (diff, b, c)
        p = tool.mcnemar_p(b, c)
        assert abs(float(other["mcnemar_p"]) - p) <= 1e-3 * p, (other, p)  # 4 digits, not 0
        for r in rows:
            assert float(r["collision_low"]) <= float(r["collision"]) <= float(r["collision_high"])
    # Wilson 95% for 3 of 10: 0.1078 to 0.6032 (Newcombe 1998, Table I); 0 of 10: 0 to 0.2775.
    low, high = tool.wilson(3, 10)
    assert abs(low - 0.1078) < 5e-5 and abs(high - 0.6032) < 5e-5, (low, high)
    low, high = tool.wilson(0, 10)
    assert low == 0.0 and abs(high - 0.2775) < 5e-5, (low, high)
    # McNemar, b = 1 and c = 9: 2 (C(10, 0) + C(10, 1)) / 2^10.
    assert tool.mcnemar_p(1, 9) == 2 * (1 + 10) / 1024
    assert tool.mcnemar_p(9, 1) == tool.mcnemar_p(1, 9)
    assert tool.mcnemar_p(5, 5) == 1.0 and tool.mcnemar_p(0, 0) == 1.0
    assert abs(tool.mcnemar_p(0, 6) - 2 / 64) < 1e-12
    assert math.isclose(tool.mcnemar_p(2, 8), 2 * (1 + 10 + 45) / 1024)
    print("test_auv_evaluate: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
