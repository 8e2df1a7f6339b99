"""Fig. 8: the safety critic over the yaw-rate action range in a few auv_pool situations:
Q1(s, a) / V_max for a from -1 to 1 (the yaw-rate command a * max_yaw_rate, a > 0 turning
left), the policy's own action and the calibrated threshold, with each situation drawn
above its curve. The situations are built here with cac_env_set_state, and the queries go
through the Python package's batch call (cac.Agent.query_safety)."""

import os
import sys

from .auv import draw_beams, draw_hull, draw_layout, draw_scale, legend_handles
from .common import DPI, InputError, save, matplotlib_pyplot

COLUMN = 4.0  # inches per situation
SIZE_ROWS = (4.25, 3.5, 0.75)  # inches: the map row, the curve row, the legend band

# The vehicle sails along +x at the forward speed command (0.9 m/s) from (-1.5, 0) toward a
# goal at (3.5, 0). Obstacles are 1 m cubes; the ones a situation does not use are stacked
# on one spot behind the vehicle, outside the beams' 120 degrees (the state holds all of
# the pool's obstacles).
VEHICLE = (-1.5, 0.0, 0.0)
SPEED = 0.9
GOAL = (3.5, 0.0)
SITUATIONS = (
    ("obstacle ahead", [(0.6, 0.0)]),
    ("obstacle ahead, to the left", [(0.6, 0.7)]),
    ("gap between two obstacles", [(0.6, 1.25), (0.6, -1.25)]),
    ("open water", []),
)
PARKED = (-4.4, -4.4)


def figure_size(n=len(SITUATIONS)):
    return (n * COLUMN, sum(SIZE_ROWS))


def import_cac():
    """The cac package: installed, or python/ of this checkout (tools/../python)."""
    try:
        import cac
        return cac
    except ImportError:
        pass
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    sys.path.insert(0, os.path.join(here, "python"))
    try:
        import cac
        return cac
    except ImportError as e:
        raise InputError("q1 needs the cac Python package and libcac.so (%s); build the "
                         "library, or set CAC_LIBRARY to it" % e) from None


def situation_state(base, obstacles, n_obstacles):
    """base: an auv_pool state from get_state (12 common values, then the environment's:
    x, y, yaw, speed, yaw_rate, speed_error, yaw_rate_error, steps, collided, start x, y,
    goal x, y, obstacle count, then x, y, length, width, yaw per obstacle)."""
    s = base.copy()
    x, y, yaw = VEHICLE
    s[12:21] = [x, y, yaw, SPEED, 0.0, 0.0, 0.0, 0.0, 0.0]
    s[21:23] = [x, y]
    s[23:25] = GOAL
    if len(obstacles) > n_obstacles:
        raise InputError("a situation has %d obstacles, the pool %d"
                         % (len(obstacles), n_obstacles))
    boxes = list(obstacles) + [PARKED] * (n_obstacles - len(obstacles))
    s[25] = n_obstacles
    for k, (bx, by) in enumerate(boxes):
        s[26 + 5 * k:31 + 5 * k] = [bx, by, 1.0, 1.0, 0.0]
    return s


def curves(agent_path, points):
    """[(name, describe dict, actions, certificates, policy action, V1 certificate)] and the
    agent's threshold (None if not calibrated)."""
    cac = import_cac()
    import numpy as np
    if not os.path.exists(agent_path):
        raise InputError("%s: no such file" % agent_path)
    try:
        agent = cac.Agent.load(agent_path)
    except cac.CacError as e:
        raise InputError("%s: %s" % (agent_path, e)) from None
    out = []
    with agent, cac.Env("auv_pool", seed=1) as env:
        if (agent.obs_dim, agent.act_dim) != (env.obs_dim, env.act_dim):
            raise InputError("%s: an agent of obs %d / act %d, auv_pool has %d / %d"
                             % (agent_path, agent.obs_dim, agent.act_dim, env.obs_dim,
                                env.act_dim))
        env.reset()
        base = env.get_state()
        n_obstacles = int(base[25])
        actions = np.linspace(-1.0, 1.0, points, dtype=np.float32).reshape(-1, 1)
        for name, obstacles in SITUATIONS:
            obs = env.set_state(situation_state(base, obstacles, n_obstacles))
            q = agent.query_safety(np.tile(obs, (points, 1)), actions)
            v = agent.query_safety(obs)
            out.append((name, env.describe(), actions[:, 0], q.certificate,
                        float(agent.act(obs)[0]), v.certificate))
        calibration = agent.calibration
    threshold = calibration["threshold"] if calibration else None
    return out, threshold


def plot(agent_path, out, points=201, title=None):
    if points < 2:
        raise InputError("--points must be 2 or more")
    rows, threshold = curves(agent_path, points)
    plt = matplotlib_pyplot()
    from .auv import load_layout
    from .common import Fields
    size = figure_size(len(rows))
    fig = plt.figure(figsize=size, layout="constrained")
    gs = fig.add_gridspec(3, len(rows), height_ratios=SIZE_ROWS)
    curve_axes = []
    for k, (name, described, actions, cert, policy_action, v1) in enumerate(rows):
        layout = load_layout(Fields("<%s>" % name, described), "")
        ax = fig.add_subplot(gs[0, k])
        draw_layout(ax, layout)
        draw_beams(ax, layout, layout["vehicle"], layout["beam_ranges"])
        draw_hull(ax, layout, layout["vehicle"])
        draw_scale(ax)
        ax.set_title(name, fontsize=11)
        cx = fig.add_subplot(gs[1, k], sharey=curve_axes[0] if curve_axes else None)
        cx.plot(actions, cert, color="#1f77b4", lw=2, label="Q1(s, a) / V_max")
        if threshold is not None and threshold <= 1:
            cx.axhline(threshold, color="red", ls="--", lw=1.2,
                       label="certified from %.3f" % threshold)
        cx.axvline(policy_action, color="0.3", ls=":", lw=1.2)
        cx.plot([policy_action], [v1], "o", color="0.2",
                label="policy's action, V1(s) / V_max")
        cx.set_xlim(-1, 1)
        cx.set_xlabel("yaw-rate command a (a > 0 turns left)")
        cx.grid(True, alpha=0.3)
        curve_axes.append(cx)
    curve_axes[0].set_ylabel("certificate Q1(s, a) / V_max")
    lo = min(min(r[3]) for r in rows)
    curve_axes[0].set_ylim(min(0.0, lo - 0.02) if lo < 0.5 else max(0.0, lo - 0.05), 1.02)
    handles, labels = curve_axes[0].get_legend_handles_labels()
    legend_ax = fig.add_subplot(gs[2, :])
    legend_ax.axis("off")
    legend_ax.legend(handles=handles + legend_handles(with_path=False), loc="center",
                     ncol=5, fontsize=9, frameon=False)
    fig.suptitle(title or "Safety critic over the yaw-rate range (%s), vehicle at %.1f m/s "
                 "heading +x; unused obstacles stacked at (%g, %g)"
                 % ((os.path.basename(agent_path), SPEED) + PARKED))
    save(fig, out)
    return tuple(round(v * DPI) for v in size)
