#!/usr/bin/python3
"""experiments/auv_action_effect.py through the package, on the shipped stage-1 agent
(models/auv_pool.cac):

1. Restoring a state and following the agent from it repeats the agent's own episode: the
   rollout that holds the agent's own first command collides exactly when the episode did,
   and within the steps the episode had left.
2. Every per-state row's outcomes equal rollouts written out here step by step, the
   critic's pick is the command of highest single-query Q1, and the summary's shares are
   the per-state rows' counts.

    CAC_LIBRARY=build/libcac.so PYTHONPATH=python test_auv_action_effect.py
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
    "auv_action_effect", os.path.join(ROOT, "experiments", "auv_action_effect.py"))
tool = importlib.util.module_from_spec(spec)
spec.loader.exec_module(tool)


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def replay_matches_episode():
    with cac.Agent.load(MODEL) as agent, cac.Env("auv_pool", None, seed=3001) as env:
        obs, states, to_collision = tool.drive(agent, env, 5)
        assert (to_collision > 0).any() and (to_collision < 0).any(), "need both endings"
        for i in range(0, len(obs), 97):
            command = float(agent.act(obs[i])[0])
            got = tool.rollout(env, agent, states[i], command, 1, 4000)
            assert got == (to_collision[i] > 0), (i, got, to_collision[i])
            if to_collision[i] > 0:
                assert tool.rollout(env, agent, states[i], command, 1, int(to_collision[i]))
                assert not tool.rollout(env, agent, states[i], command, 1,
                                        int(to_collision[i]) - 1)


def by_hand(env, agent, state, command, hold, horizon):
    o = env.set_state(state)
    for t in range(horizon):
        a = np.array([command], np.float32) if t < hold else agent.act(o)
        o, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            return info["collided"]
    return False


def rows_against_rollouts(work):
    summary, per_state = os.path.join(work, "s.csv"), os.path.join(work, "p.csv")
    args = [MODEL, "--episodes", "5", "--seed", "3001", "--states", "6", "--grid", "3",
            "--hold", "1,20", "--horizon", "120", "--csv", summary, "--per-state", per_state]
    assert tool.main(args) == 0
    rows, sums = read_rows(per_state), read_rows(summary)
    assert len(sums) == 4 and len(rows) == sum(int(s["states"]) for s in sums), (sums, rows)
    commands = [-1.0, 0.0, 1.0]
    with cac.Agent.load(MODEL) as agent, cac.Env("auv_pool", None, seed=3001) as env:
        obs, states, to_collision = tool.drive(agent, env, 5)
        for r in rows:
            i, hold = int(r["state"]), int(r["hold"])
            assert int(r["steps_to_collision"]) == to_collision[i], r
            if r["group"] == "near_collision":
                assert 0 < to_collision[i] <= 30, r
            want = "".join("x" if by_hand(env, agent, states[i], c, hold, 120) else "."
                           for c in commands)
            assert r["outcomes"] == want, (r, want)
            assert int(r["collisions"]) == want.count("x"), r
            q = [agent.query_safety(obs[i], np.array([c], np.float32)).value for c in commands]
            assert float(r["critic_pick"]) == commands[int(np.argmax(q))], (r, q)
            assert (r["critic_pick_collides"] == "True") == \
                (want[int(np.argmax(q))] == "x"), r
            assert abs(float(r["critic_spread"]) - (max(q) - min(q))) <= 1e-4, (r, q)
    for s in sums:
        mine = [r for r in rows if r["group"] == s["group"] and r["hold"] == s["hold"]]
        dependent = [r for r in mine if 0 < int(r["collisions"]) < 3]
        assert int(s["dependent_states"]) == len(dependent), s
        assert abs(float(s["dependent_share"]) - len(dependent) / len(mine)) < 1e-12, s
        everything = sum(int(r["collisions"]) == 3 for r in mine) / len(mine)
        assert abs(float(s["all_collide_share"]) - everything) < 1e-12, s
        spread = np.mean([float(r["critic_spread"]) for r in mine])
        assert abs(float(s["critic_spread"]) - spread) < 1e-9, s
        if dependent:
            avoid = np.mean([r["critic_pick_collides"] == "False" for r in dependent])
            assert abs(float(s["critic_avoids"]) - avoid) < 1e-12, s
            blind = np.mean([1 - int(r["collisions"]) / 3 for r in dependent])
            assert abs(float(s["blind_pick_avoids"]) - blind) < 1e-12, s


def main():
    replay_matches_episode()
    with tempfile.TemporaryDirectory() as work:
        rows_against_rollouts(work)
    print("auv_action_effect: 2 checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
