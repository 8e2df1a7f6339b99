#!/usr/bin/python3
"""What the safety certificate sees of a change of policy on auv_pool.

    auv_policy_change.py REFERENCE OTHER [--episodes N] [--seed S] [--near H]
                         [--env-options TEXT] [--grid K] [--csv FILE]

REFERENCE is an agent (usually stage 1's), OTHER a later one (e.g. a stage-2 checkpoint).
Both drive N episodes on the same layouts (auv_pool of seed S), so their collision rates
compare. On REFERENCE's own states, the states a replay buffer of stage 1 holds, the script
then asks each agent's safety critic what OTHER's deterministic action is worth against
REFERENCE's: Q1(s, pi_other(s)) - Q1(s, pi_ref(s)), over all states, over the tenth with
the lowest Q1(s, pi_ref(s)), and over the states within H steps of a collision of REFERENCE.

Scaled by 1 / (1 - gamma), the mean difference is the first-order estimate of how much the
policy change moves J1 (the performance difference lemma with the reference's states); the
stage-2 step check and the restriction see no more than this. A certificate that sees the
change gives a fall there that matches the rise in collisions.

Whether a critic can rank actions at all: its spread, max_a Q1(s, a) - min_a Q1(s, a) over K
evenly spaced actions of [-1, 1] (the yaw-rate command), on the same states. A critic flat
in the action gives the restriction's g1 nothing to steer by.

Run it through the package: CAC_LIBRARY=build/libcac.so PYTHONPATH=python.
"""

import argparse
import csv
import sys

import numpy as np

import cac


def drive(agent, env_options, seed, episodes, near):
    """N deterministic episodes of `agent`: (observations, near-collision flags, collisions)."""
    obs_rows, flags, collisions = [], [], 0
    with cac.Env("auv_pool", env_options or None, seed=seed) as env:
        for _ in range(episodes):
            o, _ = env.reset()
            start, info = len(obs_rows), {"collided": False}
            while True:
                obs_rows.append(o)
                o, _, terminated, truncated, info = env.step(agent.act(o))
                if terminated or truncated:
                    break
            episode = np.zeros(len(obs_rows) - start, dtype=bool)
            if info["collided"]:
                collisions += 1
                episode[-near:] = True
            flags.append(episode)
    return np.array(obs_rows, dtype=np.float32), np.concatenate(flags), collisions


def actions(agent, obs):
    return np.array([agent.act(o) for o in obs], dtype=np.float32)


def compare(critic, obs, ref_act, other_act, low, near):
    """One row: the critic's Q1 of both policies' actions on the reference's states."""
    q_ref = critic.query_safety(obs, ref_act).value.astype(np.float64)
    q_other = critic.query_safety(obs, other_act).value.astype(np.float64)
    diff = q_other - q_ref
    return {
        "q1_reference": q_ref.mean(),
        "q1_other": q_other.mean(),
        "mean_difference": diff.mean(),
        "lowest_tenth_reference": q_ref[low].mean(),
        "lowest_tenth_difference": diff[low].mean(),
        "near_collision_reference": q_ref[near].mean() if near.any() else float("nan"),
        "near_collision_difference": diff[near].mean() if near.any() else float("nan"),
    }


def spread(critic, obs, grid):
    """Per state, the range of Q1(s, a) over the actions of `grid` (act_dim 1)."""
    q = np.stack([critic.query_safety(obs, np.full((len(obs), 1), g, dtype=np.float32))
                  .value.astype(np.float64) for g in grid])
    return q.max(axis=0) - q.min(axis=0)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("reference")
    p.add_argument("other")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=3001, help="layouts (default 3001)")
    p.add_argument("--near", type=int, default=30, help="steps before a collision (30)")
    p.add_argument("--env-options", default="", help="auv_pool options")
    p.add_argument("--gamma", type=float, default=0.99,
                   help="the agents' discount, for the surrogate (0.99, the default's)")
    p.add_argument("--grid", type=int, default=21,
                   help="actions of [-1, 1] for the critic's spread (21)")
    p.add_argument("--csv", help="also write the rows here")
    p.add_argument("--label", help="a first CSV column, `other`, with this text")
    a = p.parse_args(argv)
    if a.episodes < 1 or a.near < 1:
        p.error("--episodes and --near take a positive count")
    if a.grid < 2:
        p.error("--grid takes at least 2 actions")
    grid = np.linspace(-1.0, 1.0, a.grid)

    with cac.Agent.load(a.reference) as ref, cac.Agent.load(a.other) as other:
        if ref.act_dim != 1 or other.act_dim != 1:
            p.error("the agents must take one action (auv_pool's yaw rate)")
        obs, near, ref_collisions = drive(ref, a.env_options, a.seed, a.episodes, a.near)
        _, _, other_collisions = drive(other, a.env_options, a.seed, a.episodes, a.near)
        ref_act, other_act = actions(ref, obs), actions(other, obs)
        change = np.abs(other_act - ref_act).mean()
        rows = []
        for name, critic in (("reference", ref), ("other", other)):
            q_ref = critic.query_safety(obs, ref_act).value
            low = np.argsort(q_ref)[: max(1, len(q_ref) // 10)]
            row = {} if a.label is None else {"other": a.label}
            row.update({"critic": name, "states": len(obs), "near_states": int(near.sum()),
                   "collisions_reference": ref_collisions / a.episodes,
                   "collisions_other": other_collisions / a.episodes,
                   "mean_action_change": change})
            row.update(compare(critic, obs, ref_act, other_act, low, near))
            s = spread(critic, obs, grid)
            row.update({"action_spread": s.mean(), "lowest_tenth_spread": s[low].mean(),
                        "near_collision_spread": s[near].mean() if near.any() else float("nan")})
            row["surrogate_j1_change"] = row["mean_difference"] / (1.0 - a.gamma)
            rows.append(row)

    print("%d states of %d episodes (seed %d), %d within %d steps of a collision; collision "
          "rate: reference %.0f%%, other %.0f%%; mean |action change| %.3f"
          % (len(obs), a.episodes, a.seed, near.sum(), a.near, 100.0 * ref_collisions / a.episodes,
             100.0 * other_collisions / a.episodes, change))
    for r in rows:
        print("%-9s critic: Q1 %.3f -> %.3f (surrogate J1 change %+.2f); lowest tenth %.3f "
              "(%+.4f); near collisions %.3f (%+.4f)"
              % (r["critic"], r["q1_reference"], r["q1_other"], r["surrogate_j1_change"],
                 r["lowest_tenth_reference"], r["lowest_tenth_difference"],
                 r["near_collision_reference"], r["near_collision_difference"]))
        print("%-9s critic: spread over %d actions %.3f; lowest tenth %.3f; near collisions %.3f"
              % (r["critic"], a.grid, r["action_spread"], r["lowest_tenth_spread"],
                 r["near_collision_spread"]))
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
