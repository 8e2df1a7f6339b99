#!/usr/bin/python3
"""experiments/auv_policy_change.py through the package, on the shipped stage-1 agent
(models/auv_pool.cac):

1. The agent against itself: no action changes, every difference exactly 0, the same
   collisions.
2. Against an untrained agent: the CSV's means equal those recomputed here state by state
   with single queries (cac_query_safety, not the batch call the script uses), and the
   surrogate is the mean difference over 1 - gamma; the spread of each critic over the
   action grid equals the range of single queries at every grid action.

    CAC_LIBRARY=build/libcac.so PYTHONPATH=python test_auv_policy_change.py
"""

import csv
import importlib.util
import os
import sys
import tempfile

import numpy as np

import cac

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MODEL = os.path.join(ROOT, "models", "auv_pool.cac")
spec = importlib.util.spec_from_file_location(
    "auv_policy_change", os.path.join(ROOT, "experiments", "auv_policy_change.py"))
tool = importlib.util.module_from_spec(spec)
spec.loader.exec_module(tool)


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def against_itself(work):
    out = os.path.join(work, "same.csv")
    assert tool.main([MODEL, MODEL, "--episodes", "3", "--seed", "5", "--csv", out]) == 0
    rows = read_rows(out)
    assert [r["critic"] for r in rows] == ["reference", "other"], rows
    for r in rows:
        assert float(r["mean_action_change"]) == 0.0, r
        for key in ("mean_difference", "lowest_tenth_difference", "surrogate_j1_change"):
            assert float(r[key]) == 0.0, (key, r)
        assert r["collisions_reference"] == r["collisions_other"], r
        assert float(r["action_spread"]) > 0.0, r
        assert int(r["states"]) > 3, r
    assert rows[0]["action_spread"] == rows[1]["action_spread"], rows


def against_untrained(work):
    fresh = os.path.join(work, "fresh.cac")
    with cac.Agent(17, 1, "actor_hidden=16,16;critic_hidden=16,16", seed=9) as a:
        a.save(fresh)
    out = os.path.join(work, "fresh.csv")
    assert tool.main([MODEL, fresh, "--episodes", "2", "--seed", "5", "--grid", "5",
                      "--csv", out]) == 0
    rows = {r["critic"]: r for r in read_rows(out)}
    with cac.Agent.load(MODEL) as ref, cac.Agent.load(fresh) as other:
        obs, near, _ = tool.drive(ref, "", 5, 2, 30)
        assert len(obs) == int(rows["reference"]["states"])
        ref_act, other_act = tool.actions(ref, obs), tool.actions(other, obs)
        change = np.abs(other_act - ref_act).mean()
        assert change > 0.01
        assert abs(float(rows["reference"]["mean_action_change"]) - change) < 1e-6
        for name, critic in (("reference", ref), ("other", other)):
            diffs = [critic.query_safety(o, b).value - critic.query_safety(o, a).value
                     for o, a, b in zip(obs, ref_act, other_act)]
            mean = float(np.mean(diffs))
            got = float(rows[name]["mean_difference"])
            assert abs(got - mean) <= 1e-4 * (1 + abs(mean)), (name, got, mean)
            surrogate = float(rows[name]["surrogate_j1_change"])
            assert abs(surrogate - got / (1 - 0.99)) <= 1e-6 * (1 + abs(surrogate)), name
            ranges = []
            for o in obs:
                q = [critic.query_safety(o, np.array([g], np.float32)).value
                     for g in (-1.0, -0.5, 0.0, 0.5, 1.0)]
                ranges.append(max(q) - min(q))
            ranges = np.array(ranges)
            q_ref = critic.query_safety(obs, ref_act).value  # the tool's order of states
            low = np.argsort(q_ref)[: max(1, len(q_ref) // 10)]
            for key, want in (("action_spread", ranges.mean()),
                              ("lowest_tenth_spread", ranges[low].mean()),
                              ("near_collision_spread", ranges[near].mean() if near.any()
                               else float("nan"))):
                got = float(rows[name][key])
                assert (np.isnan(want) and np.isnan(got)) or \
                    abs(got - want) <= 1e-4 * (1 + abs(want)), (name, key, got, want)


def main():
    with tempfile.TemporaryDirectory() as work:
        against_itself(work)
        against_untrained(work)
    print("auv_policy_change: 2 checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
