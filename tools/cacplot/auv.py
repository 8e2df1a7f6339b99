"""Fig. 6-7: auv_pool episodes recorded by tools/record_auv, one panel each: the pool and
its walls, the obstacles, start and goal, the range-finder beams at chosen states, the hull
at the start and the end, and the path coloured by the certificate V1(s) / V_max (one colour
bar for all panels), with a legend and a metre scale. draw_layout() also serves q1.py."""

import math

from .common import (CERTIFICATE_CMAP, DPI, Fields, InputError, read_json, save,
                     matplotlib_pyplot)

PANEL = 4.75  # inches per panel side (quarter inches: sizes times DPI are whole pixels)
LEGEND_ENTRIES = 9  # the most legend_handles() returns

WALL, WATER, OBSTACLE = "0.55", "#e6f0fa", "0.25"
GOAL, BEAM, HULL = "#2ca02c", "#ff7f0e", "black"


def grid_shape(n):
    cols = 1 if n == 1 else 2 if n <= 4 else 3
    return int(math.ceil(n / cols)), cols


def legend_shape(n):
    """(columns, inches of height) of the legend band below n panels."""
    ncol = {1: 2, 2: 4}.get(grid_shape(n)[1], 5)
    return ncol, 0.25 * math.ceil(LEGEND_ENTRIES / ncol) + 0.25


def figure_size(n):
    """Inches of the figure for n episodes (the PNG is this times common.DPI)."""
    rows, cols = grid_shape(n)
    return (cols * PANEL + 1.0, rows * PANEL + legend_shape(n)[1])


def load_layout(f, prefix):
    """The describe JSON's layout under `prefix` ("layout." or ""), checked."""
    p = prefix
    layout = {
        "half_size": f.get(p + "pool.half_size", "number"),
        "wall": f.get(p + "pool.wall_thickness", "number"),
        "goal": (f.get(p + "goal.x", "number"), f.get(p + "goal.y", "number"),
                 f.get(p + "goal.radius", "number")),
        "start": (f.get(p + "start.x", "number"), f.get(p + "start.y", "number")),
        "hull": (f.get(p + "vehicle.length", "number"), f.get(p + "vehicle.width", "number")),
        "vehicle": (f.get(p + "vehicle.x", "number"), f.get(p + "vehicle.y", "number"),
                    f.get(p + "vehicle.yaw", "number")),
        "max_range": f.get(p + "max_range", "number"),
        "obstacles": [], "beam_angles": [], "beam_ranges": [],
    }
    for i, _ in enumerate(f.get(p + "obstacles", "list")):
        sub = Fields(f.path, f.get(p + "obstacles")[i])
        try:
            layout["obstacles"].append(tuple(sub.get(k, "number")
                                             for k in ("x", "y", "length", "width", "yaw")))
        except InputError as e:
            raise InputError(str(e).replace("field '", "field '%sobstacles[%d]." % (p, i), 1)) \
                from None
    for i, _ in enumerate(f.get(p + "beams", "list")):
        sub = Fields(f.path, f.get(p + "beams")[i])
        try:
            layout["beam_angles"].append(sub.get("angle", "number"))
            layout["beam_ranges"].append(sub.get("range", "number"))
        except InputError as e:
            raise InputError(str(e).replace("field '", "field '%sbeams[%d]." % (p, i), 1)) \
                from None
    return layout


def load(path):
    data = read_json(path)
    if not isinstance(data, dict):
        raise InputError("%s: not a JSON object (expected a record_auv episode)" % path)
    f = Fields(path, data)
    if "layout" not in data and data.get("env") == "auv_pool":  # a bare cac_env_describe
        return {"path": path, "layout": load_layout(f, ""), "poses": None}
    ep = {"path": path, "layout": load_layout(f, "layout.")}
    ep["poses"] = f.numbers("poses", (None, 3))
    n = len(ep["poses"])
    if n == 0:
        raise InputError("%s: field 'poses' is empty" % path)
    if "certificates" not in data:
        raise InputError("%s: missing field 'certificates' (V1 along the path: record the "
                         "episode with this version of tools/record_auv)" % path)
    ep["certificates"] = f.numbers("certificates", (n,))
    beams = len(ep["layout"]["beam_angles"])
    ep["ranges"] = f.numbers("ranges", (n, beams)) if "ranges" in data else None
    ep["outcome"] = f.get("outcome", default="?")
    ep["steps"] = f.get("steps", default=n - 1)
    ep["corner"] = f.get("corner", default=None)
    ep["episode"] = f.get("episode", default=None)
    threshold = f.get("threshold", default=None)
    ep["threshold"] = threshold if isinstance(threshold, (int, float)) else None
    return ep


def box_corners(x, y, length, width, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * dx - s * dy, y + s * dx + c * dy)
            for dx, dy in ((length / 2, width / 2), (-length / 2, width / 2),
                           (-length / 2, -width / 2), (length / 2, -width / 2))]


def draw_layout(ax, layout):
    """Walls, water, obstacles, start and goal on ax, in metres."""
    from matplotlib.patches import Circle, Polygon, Rectangle
    h, w = layout["half_size"], layout["wall"]
    ax.add_patch(Rectangle((-h - w, -h - w), 2 * (h + w), 2 * (h + w), color=WALL, zorder=0))
    ax.add_patch(Rectangle((-h, -h), 2 * h, 2 * h, color=WATER, zorder=0))
    for box in layout["obstacles"]:
        ax.add_patch(Polygon(box_corners(*box), closed=True, color=OBSTACLE, zorder=2))
    gx, gy, gr = layout["goal"]
    ax.add_patch(Circle((gx, gy), gr, facecolor=GOAL, alpha=0.15, zorder=1))
    ax.add_patch(Circle((gx, gy), gr, fill=False, edgecolor=GOAL, ls="--", lw=1.2, zorder=1))
    ax.plot([gx], [gy], marker="*", color=GOAL, ms=12, zorder=5)
    ax.set_xlim(-h - w, h + w)
    ax.set_ylim(-h - w, h + w)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_hull(ax, layout, pose, face="white", edge=HULL):
    from matplotlib.patches import Polygon
    length, width = layout["hull"]
    ax.add_patch(Polygon(box_corners(pose[0], pose[1], length, width, pose[2]), closed=True,
                         facecolor=face, edgecolor=edge, lw=1.4, zorder=6))
    # a tick at the bow, so the heading reads at a glance
    ax.plot([pose[0], pose[0] + 0.5 * length * math.cos(pose[2])],
            [pose[1], pose[1] + 0.5 * length * math.sin(pose[2])],
            color=edge if face == "white" else "white", lw=1.4, zorder=7)


def draw_beams(ax, layout, pose, ranges):
    x, y, yaw = pose
    for angle, r in zip(layout["beam_angles"], ranges):
        ex, ey = x + r * math.cos(yaw + angle), y + r * math.sin(yaw + angle)
        ax.plot([x, ex], [y, ey], color=BEAM, lw=0.9, alpha=0.85, zorder=4)
        if r < layout["max_range"]:  # the beam hit something
            ax.plot([ex], [ey], marker=".", color=BEAM, ms=5, zorder=4)


def draw_scale(ax, metres=1.0):
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar
    ax.add_artist(AnchoredSizeBar(ax.transData, metres, "%g m" % metres, loc="lower right",
                                  pad=0.4, borderpad=0.3, sep=3, size_vertical=0.06,
                                  frameon=True, fontproperties={"size": 8}))


def legend_handles(with_path=True, threshold=None):
    """Proxy artists for the legend: the layout's, and with_path those of an episode."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    handles = [Patch(color=WALL, label="wall"), Patch(color=OBSTACLE, label="obstacle"),
               Patch(facecolor=GOAL, alpha=0.3, edgecolor=GOAL, ls="--", label="goal region"),
               Line2D([], [], color=BEAM, lw=1, marker=".", label="range-finder beams (dot: hit)")]
    if not with_path:
        return handles + [Patch(facecolor="white", edgecolor=HULL, label="vehicle hull")]
    from matplotlib import colormaps
    handles += [Patch(facecolor="white", edgecolor=HULL, label="hull at the start"),
                Patch(facecolor=HULL, edgecolor=HULL, label="hull at the end (red: collision)"),
                Line2D([], [], color=colormaps[CERTIFICATE_CMAP](0.6), lw=2.5,
                       label="path, coloured by V1/V_max"),
                Line2D([], [], marker="v", color="red", ls="", label="lowest V1 on the path")]
    if threshold is not None:
        handles.append(Line2D([], [], color="red", lw=1.5,
                              label="certified from %.3f (colour bar)" % threshold))
    return handles


def beam_states(ep, every):
    """Indices of the states whose beams are drawn: every `every` steps, or (every = 0) the
    start and the state of the lowest certificate (more beams hide the path)."""
    n = len(ep["poses"])
    if every > 0:
        return list(range(0, n, every))
    low = min(range(n), key=lambda i: ep["certificates"][i])
    return sorted({0, low})


def draw_episode(ax, ep, norm, beam_every):
    from matplotlib.collections import LineCollection
    layout = ep["layout"]
    draw_layout(ax, layout)
    draw_scale(ax)
    poses = ep["poses"]
    if poses is None:  # a bare layout: the vehicle and its beams where it is
        draw_hull(ax, layout, layout["vehicle"])
        draw_beams(ax, layout, layout["vehicle"], layout["beam_ranges"])
        ax.set_title(ep["path"], fontsize=10)
        return
    cert = ep["certificates"]
    for i in beam_states(ep, beam_every):
        ranges = ep["ranges"][i] if ep["ranges"] is not None else (
            layout["beam_ranges"] if i == 0 else None)
        if ranges is not None:
            draw_beams(ax, layout, poses[i], ranges)
    segments = [[(a[0], a[1]), (b[0], b[1])] for a, b in zip(poses, poses[1:])]
    # Each segment takes the certificate of the state it leaves.
    lines = LineCollection(segments, cmap=CERTIFICATE_CMAP, norm=norm, lw=2.6, zorder=3,
                           capstyle="round")
    lines.set_array(cert[:-1] if len(cert) > 1 else cert)
    ax.add_collection(lines)
    low = min(range(len(cert)), key=lambda i: cert[i])
    ax.plot([poses[low][0]], [poses[low][1]], marker="v", color="red", ms=8, zorder=8)
    draw_hull(ax, layout, poses[0])
    draw_hull(ax, layout, poses[-1], face="red" if ep["outcome"] == "collision" else HULL)
    name = "episode %s" % ep["episode"] if ep["episode"] is not None else ep["path"]
    corner = ", corner %s" % ep["corner"] if ep["corner"] is not None else ""
    ax.set_title("%s%s: %s after %s steps\nlowest V1/V_max %.3f" % (
        name, corner, ep["outcome"], ep["steps"], cert[low]), fontsize=10)


def plot(paths, out, beam_every=0, title=None, vmin=0.0):
    episodes = [load(p) for p in paths]
    plt = matplotlib_pyplot()
    from matplotlib.colors import Normalize
    from matplotlib.cm import ScalarMappable
    rows, cols = grid_shape(len(episodes))
    size = figure_size(len(episodes))
    fig = plt.figure(figsize=size, layout="constrained")
    ncol, legend_height = legend_shape(len(episodes))
    gs = fig.add_gridspec(rows + 1, cols, height_ratios=[PANEL] * rows + [legend_height])
    if not 0.0 <= vmin < 1.0:
        raise InputError("--vmin must be in [0, 1)")
    # Certificates of a good policy sit near 1: a higher vmin spreads the colours there
    # (values below it take the lowest colour).
    norm = Normalize(vmin, 1.0, clip=True)
    axes = []
    for k, ep in enumerate(episodes):
        ax = fig.add_subplot(gs[k // cols, k % cols])
        draw_episode(ax, ep, norm, beam_every)
        axes.append(ax)
    has_path = any(ep["poses"] is not None for ep in episodes)
    if has_path:
        bar = fig.colorbar(ScalarMappable(norm=norm, cmap=CERTIFICATE_CMAP), ax=axes,
                           shrink=0.8, pad=0.02)
        bar.set_label("certificate V1(s) / V_max" + (
            " (below %g: lowest colour)" % vmin if vmin > 0 else ""))
        thresholds = {ep["threshold"] for ep in episodes
                      if ep.get("threshold") is not None and vmin <= ep["threshold"] <= 1}
        for t in thresholds:
            bar.ax.axhline(t, color="red", lw=1.5)
    else:
        thresholds = set()
    legend_ax = fig.add_subplot(gs[rows, :])
    legend_ax.axis("off")
    legend_ax.legend(handles=legend_handles(has_path, min(thresholds) if len(thresholds) == 1
                                            else None),
                     loc="center", ncol=ncol, fontsize=9, frameon=False)
    fig.suptitle(title or "auv_pool episodes (deterministic policy)")
    save(fig, out)
    return tuple(round(v * DPI) for v in size)
