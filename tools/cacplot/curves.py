"""Training curves of both stages on one step axis (the shape of the paper's Fig. 5), from
the metrics CSV of examples/train_cartpole --metrics or cac.Agent.train(metrics=...): one
row per progress call, the stage, env_steps (counted over the agent's life, so stage 2
follows stage 1) and the recent_* figures over the last episodes of that cac_train call.
Several files, each with a label, draw side by side (the AUV's CAC and unrestricted stage 2
from one stage-1 agent)."""

import os

from .common import DPI, InputError, read_csv, save, matplotlib_pyplot

REQUIRED = ("stage", "env_steps", "episodes", "recent_safe_rate", "recent_return_safety",
            "recent_return_navigation")
SIZE = (9.0, 8.0)  # inches

PANELS = (("recent_safe_rate", "safe rate (%)", 100.0),
          ("recent_return_safety", "safety return R1\n(sum of r1 per episode)", 1.0),
          ("recent_return_navigation", "navigation return R2\n(sum of r2 per episode)", 1.0))


def load_runs(paths, labels):
    if labels and len(labels) != len(paths):
        raise InputError("%d --label for %d CSV files: give one per file, in order"
                         % (len(labels), len(paths)))
    runs = []
    for i, path in enumerate(paths):
        rows = read_csv(path, REQUIRED)
        for n, r in enumerate(rows, start=2):
            if r["stage"] not in (1.0, 2.0):
                raise InputError("%s:%d: column stage is %g, not 1 or 2" % (path, n, r["stage"]))
        label = labels[i] if labels else os.path.splitext(os.path.basename(path))[0]
        runs.append((label, rows))
    return runs


def plot(paths, out, labels=None, title=None):
    runs = load_runs(paths, labels)
    plt = matplotlib_pyplot()
    fig, axes = plt.subplots(len(PANELS), 1, figsize=SIZE, sharex=True, layout="constrained")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    # Stage 1 ends at a run's last stage-1 row; runs continued from one stage-1 agent share it.
    stage1_ends = {max(r["env_steps"] for r in rows if r["stage"] == 1)
                   for _, rows in runs if any(r["stage"] == 1 for r in rows)}
    any_stage2 = any(r["stage"] == 2 for _, rows in runs for r in rows)
    boundaries = sorted(stage1_ends) if any_stage2 else []
    x_min = min(0.0, min(r["env_steps"] for _, rows in runs for r in rows))
    for ax, (column, ylabel, scale) in zip(axes, PANELS):
        if boundaries:
            ax.axvspan(x_min, boundaries[0], color="0.92", zorder=0)
            for b in boundaries:
                ax.axvline(b, color="0.4", lw=1, ls="--", zorder=1)
        for k, (label, rows) in enumerate(runs):
            colour = colours[k % len(colours)]
            for stage, style in ((1, ":"), (2, "-")):
                # Rows before the first finished episode of a call have no recent figures.
                pts = [(r["env_steps"], r[column] * scale) for r in rows
                       if r["stage"] == stage and r["episodes"] > 0]
                if pts:
                    xs, ys = zip(*pts)
                    # One legend entry per run: its stage-2 line, or stage 1 if it has no 2.
                    has_stage2 = any(r["stage"] == 2 for r in rows)
                    ax.plot(xs, ys, style if len(runs) > 1 else "-", color=colour, lw=1.6,
                            label=label if stage == 2 or not has_stage2 else None)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=x_min)
    axes[0].set_ylim(-3, 103)
    axes[-1].set_xlabel("environment steps (stage 1, then stage 2)")
    if boundaries:
        top = axes[0]
        top.text(x_min, 1.02, "  stage 1 (safety)", transform=top.get_xaxis_transform(),
                 ha="left", va="bottom", fontsize=9, color="0.3")
        top.text(boundaries[-1], 1.02, "  stage 2 (navigation)",
                 transform=top.get_xaxis_transform(), ha="left", va="bottom", fontsize=9,
                 color="0.3")
    handles, names = axes[0].get_legend_handles_labels()
    if len(runs) > 1 and any(any(r["stage"] == 1 for r in rows) for _, rows in runs):
        from matplotlib.lines import Line2D
        handles += [Line2D([], [], color="0.3", ls=":"), Line2D([], [], color="0.3", ls="-")]
        names += ["stage-1 rows", "stage-2 rows"]
    if handles:
        axes[0].legend(handles, names, loc="best", fontsize=9)
    fig.suptitle(title or "Training curves (recent episodes at each progress call)")
    save(fig, out)
    return tuple(round(v * DPI) for v in SIZE)
