#!/usr/bin/python3
"""What a yaw-rate command changes on auv_pool, by rollouts, beside what the safety critic says.

    auv_action_effect.py AGENT [--episodes N] [--seed S] [--states M] [--near H]
                         [--grid K] [--hold K1,K2,..] [--horizon T] [--env-options TEXT]
                         [--csv FILE] [--per-state FILE]

AGENT drives N deterministic episodes on the layouts of seed S. From M of its states drawn
at random, and from up to M of those within H steps of one of its collisions, the script
restores the environment's state, holds each of K evenly spaced commands of [-1, 1] for k
steps, lets AGENT drive on, and records whether the vehicle collided within T steps (the
hold included). A restored state steps the same bits again, so one rollout per command is
exact. Steps are the environment's: with auv_pool's action_repeat=R a step is R periods.

For each hold length k and each group of states it reports the share of states whose
outcome depends on the command (one collides, another does not) and, on those states, how
often the command the safety critic scores highest, argmax_a Q1(s, a), avoids the collision
against the share of commands that avoid it (what a blind pick gets). Q1(s, a) is the value
of taking a once: with k = 1 the share of dependent states says how much one command can
matter at all, and so whether a critic flat in the action is wrong or right.

Run it through the package: CAC_LIBRARY=build/libcac.so PYTHONPATH=python.
"""

import argparse
import csv
import sys

import numpy as np

import cac


def drive(agent, env, episodes):
    """N deterministic episodes: (observations, environment states, steps to the episode's
    collision or -1 where it ended otherwise)."""
    obs_rows, states, to_collision = [], [], []
    for _ in range(episodes):
        o, _ = env.reset()
        start, info = len(obs_rows), {"collided": False}
        while True:
            obs_rows.append(o)
            states.append(env.get_state())
            o, _, terminated, truncated, info = env.step(agent.act(o))
            if terminated or truncated:
                break
        n = len(obs_rows) - start
        to_collision.extend(range(n, 0, -1) if info["collided"] else [-1] * n)
    return np.array(obs_rows, dtype=np.float32), states, np.array(to_collision)


def rollout(env, agent, state, command, hold, horizon):
    """True if holding `command` for `hold` steps from `state`, then following `agent`,
    collides within `horizon` steps."""
    o = env.set_state(state)
    held = np.array([command], dtype=np.float32)
    for t in range(horizon):
        o, _, terminated, truncated, info = env.step(held if t < hold else agent.act(o))
        if terminated or truncated:
            return info["collided"]
    return False


def pick(rng, candidates, m):
    return np.sort(rng.choice(candidates, size=min(m, len(candidates)), replace=False))


def summarize(rows):
    """One summary row from the per-state rows of one group and hold length."""
    dependent = [r for r in rows if 0 < r["collisions"] < r["commands"]]
    out = {"states": len(rows), "dependent_states": len(dependent),
           "dependent_share": len(dependent) / len(rows) if rows else float("nan"),
           "all_collide_share":
               sum(r["collisions"] == r["commands"] for r in rows) / len(rows) if rows
               else float("nan")}
    if dependent:
        out["critic_avoids"] = float(np.mean([not r["critic_pick_collides"] for r in dependent]))
        out["blind_pick_avoids"] = float(np.mean([1.0 - r["collisions"] / r["commands"]
                                                  for r in dependent]))
        out["critic_spread_dependent"] = float(np.mean([r["critic_spread"] for r in dependent]))
    else:
        out.update(critic_avoids=float("nan"), blind_pick_avoids=float("nan"),
                   critic_spread_dependent=float("nan"))
    out["critic_spread"] = float(np.mean([r["critic_spread"] for r in rows])) if rows \
        else float("nan")
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("agent")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=3001, help="layouts (default 3001)")
    p.add_argument("--states", type=int, default=200, help="states of each group (200)")
    p.add_argument("--near", type=int, default=30, help="steps before a collision (30)")
    p.add_argument("--grid", type=int, default=9, help="commands of [-1, 1] (9)")
    p.add_argument("--hold", default="1,10,30", help="hold lengths in steps (1,10,30)")
    p.add_argument("--horizon", type=int, default=300, help="steps of each rollout (300)")
    p.add_argument("--env-options", default="", help="auv_pool options")
    p.add_argument("--csv", help="write the summary rows here")
    p.add_argument("--per-state", help="write one row per state and hold length here")
    a = p.parse_args(argv)
    if min(a.episodes, a.states, a.near, a.horizon) < 1:
        p.error("--episodes, --states, --near and --horizon take a positive count")
    if a.grid < 2:
        p.error("--grid takes at least 2 commands")
    if a.seed < 0:
        p.error("--seed takes a seed >= 0")
    try:
        holds = sorted({int(k) for k in a.hold.split(",")})
    except ValueError:
        p.error("--hold takes a comma-separated list of step counts")
    if not holds or min(holds) < 1 or max(holds) > a.horizon:
        p.error("--hold takes step counts from 1 to --horizon")
    commands = np.linspace(-1.0, 1.0, a.grid)
    rng = np.random.default_rng(a.seed)

    with cac.Agent.load(a.agent) as agent, \
            cac.Env("auv_pool", a.env_options or None, seed=a.seed) as env:
        if agent.act_dim != 1:
            p.error("the agent must take one action (auv_pool's yaw rate)")
        obs, states, to_collision = drive(agent, env, a.episodes)
        near = np.flatnonzero((to_collision > 0) & (to_collision <= a.near))
        groups = {"all": pick(rng, np.arange(len(obs)), a.states),
                  "near_collision": pick(rng, near, a.states) if len(near) else near}
        per_state, summary = [], []
        for group, chosen in groups.items():
            q = np.stack([agent.query_safety(obs[chosen], np.full((len(chosen), 1), c,
                                                                  dtype=np.float32)).value
                          for c in commands]) if len(chosen) else np.zeros((a.grid, 0))
            for k in holds:
                rows = []
                for j, i in enumerate(chosen):
                    collided = [rollout(env, agent, states[i], c, k, a.horizon)
                                for c in commands]
                    best = int(np.argmax(q[:, j]))
                    rows.append({"group": group, "hold": k, "state": int(i),
                                 "steps_to_collision": int(to_collision[i]),
                                 "commands": a.grid, "collisions": int(sum(collided)),
                                 "outcomes": "".join("x" if c else "." for c in collided),
                                 "critic_pick": float(commands[best]),
                                 "critic_pick_collides": bool(collided[best]),
                                 "critic_spread": float(q[:, j].max() - q[:, j].min())})
                per_state.extend(rows)
                summary.append({"group": group, "hold": k, **summarize(rows)})

    print("%d states of %d episodes (seed %d), %d within %d steps of a collision; %d commands, "
          "rollouts of up to %d steps" % (len(obs), a.episodes, a.seed, len(near), a.near,
                                          a.grid, a.horizon))
    for s in summary:
        print("%-14s hold %3d: %3d states, outcome depends on the command at %5.1f%% (all "
              "collide %5.1f%%); there the critic's pick avoids it %5.1f%%, a blind pick "
              "%5.1f%%; critic spread %.3f"
              % (s["group"], s["hold"], s["states"], 100 * s["dependent_share"],
                 100 * s["all_collide_share"], 100 * s["critic_avoids"],
                 100 * s["blind_pick_avoids"], s["critic_spread"]))
    for path, rows in ((a.csv, summary), (a.per_state, per_state)):
        if path and rows:
            with open(path, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(rows[0]))
                w.writeheader()
                w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
