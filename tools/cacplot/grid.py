"""Fig. 4: the certificate over a grid of initial cart-pole states (x, theta), beside what
Monte Carlo rollouts from the same states show: the share that stays safe for the
calibration horizon and the discounted safety return G / V_max the certificate estimates.
Three panels on one colour scale, from examples/certify_cartpole --grid-json."""

import math

from .common import CERTIFICATE_CMAP, DPI, Fields, InputError, read_json, save, matplotlib_pyplot

SIZE = (14.0, 4.75)  # inches


def load(path):
    f = Fields(path, read_json(path))
    if not isinstance(f.data, dict):
        raise InputError("%s: not a JSON object (expected certify_cartpole --grid-json)" % path)
    x_edges = f.numbers("x_edges")
    theta_edges = f.numbers("theta_edges")
    if len(x_edges) < 2 or len(theta_edges) < 2:
        raise InputError("%s: x_edges and theta_edges need 2 or more entries" % path)
    shape = (len(theta_edges) - 1, len(x_edges) - 1)
    grid = {"x_edges": x_edges, "theta_edges": theta_edges}
    for key in ("certificate", "safe_rate", "discounted_return"):
        grid[key] = f.numbers(key, shape)
    grid["certified"] = f.numbers("certified", shape) if "certified" in f.data else None
    for key in ("threshold", "horizon", "rollouts_per_cell", "rollout_steps"):
        grid[key] = f.get(key, "number", None)
    return grid


def plot(path, out, title=None):
    g = load(path)
    plt = matplotlib_pyplot()
    fig, axes = plt.subplots(1, 3, figsize=SIZE, sharey=True, layout="constrained")
    theta_deg = [t * 180 / math.pi for t in g["theta_edges"]]
    horizon = "%d" % g["horizon"] if g["horizon"] is not None else "the horizon's"
    rollout = "%d" % g["rollout_steps"] if g["rollout_steps"] is not None else "the rollout's"
    panels = (("certificate", "certificate V1(s0) / V_max"),
              ("safe_rate", "Monte Carlo: share safe for %s steps" % horizon),
              ("discounted_return", "Monte Carlo: discounted safety return\n"
                                    "G / V_max over %s steps" % rollout))
    mesh = None
    for ax, (key, name) in zip(axes, panels):
        mesh = ax.pcolormesh(g["x_edges"], theta_deg, g[key], cmap=CERTIFICATE_CMAP,
                             vmin=0.0, vmax=1.0, shading="flat")
        ax.set_title(name, fontsize=11)
        ax.set_xlabel("cart position x (m)")
        ax.set_aspect("auto")
    axes[0].set_ylabel("pole angle theta (degrees)")
    threshold = g["threshold"]
    if threshold is not None:
        axes[0].set_title(panels[0][1] + ("\nhatched: not certified (threshold %.3f)" % threshold
                                          if threshold <= 1 else
                                          "\ncalibration certified no state"), fontsize=11)
    if threshold is not None and threshold <= 1:
        # Hatch the cells where most start states are not certified: a contour of a coarse
        # grid near the threshold wanders between cells.
        from matplotlib.patches import Rectangle
        shares = g["certified"] or [[1.0 if v >= threshold else 0.0 for v in row]
                                    for row in g["certificate"]]
        for i, row in enumerate(shares):
            for j, share in enumerate(row):
                if share < 0.5:
                    x0, x1 = g["x_edges"][j], g["x_edges"][j + 1]
                    t0, t1 = theta_deg[i], theta_deg[i + 1]
                    axes[0].add_patch(Rectangle((x0, t0), x1 - x0, t1 - t0, fill=False,
                                                hatch="///", edgecolor="white", lw=0))
    bar = fig.colorbar(mesh, ax=list(axes), shrink=0.9, pad=0.01)
    bar.set_label("one scale for all three (0 unsafe, 1 safe)")
    rollouts = g["rollouts_per_cell"]
    fig.suptitle(title or "Cart-pole: certificate against Monte Carlo over initial states at rest"
                 + (" (%d rollouts per cell)" % rollouts if rollouts else ""))
    save(fig, out)
    return tuple(round(v * DPI) for v in SIZE)
