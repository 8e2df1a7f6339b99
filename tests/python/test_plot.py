"""The picture tool tools/plot.py: every subcommand on small generated inputs writes a valid
PNG of its figure's size, and bad input ends with a message and exit status 1, never a
traceback.

Run: CAC_LIBRARY=build/libcac.so PYTHONPATH=python python3 -m pytest -q tests/python/test_plot.py
Needs matplotlib (Debian: python3-matplotlib; skipped without it); the q1 and metrics tests
also need the cac package and libcac.so (skipped without them).
"""

import json
import math
import os
import struct
import subprocess
import sys
import zlib

import pytest

pytest.importorskip("matplotlib", reason="matplotlib absent (Debian: python3-matplotlib)")

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
PLOT = os.path.join(REPO, "tools", "plot.py")
sys.path.insert(0, os.path.join(REPO, "tools"))

from cacplot import auv, cli, common, curves, grid, q1  # noqa: E402
from c_sources import metrics_header  # noqa: E402

METRICS_HEADER = metrics_header()


def png_size(path):
    """(width, height) of a PNG, after checking its signature, the IHDR chunk's CRC and
    that the file ends with IEND."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "%s: not a PNG signature" % path
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13, "%s: no IHDR first" % path
    body = data[16:16 + length]
    (crc,) = struct.unpack(">I", data[16 + length:20 + length])
    assert zlib.crc32(kind + body) == crc, "%s: IHDR CRC mismatch" % path
    assert data[-12:] == b"\x00\x00\x00\x00IEND\xaeB`\x82", "%s: does not end with IEND" % path
    return struct.unpack(">II", body[:8])


def pixels(size_inches):
    return tuple(round(v * common.DPI) for v in size_inches)


def run(args, capsys):
    """cli.main in this process: (status, stdout, stderr)."""
    status = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return status, out, err


# ---- inputs ---------------------------------------------------------------------------


def write_metrics(path, stage1=5, stage2=5, every=1000, offset=0, stages=(1, 2)):
    rows = [METRICS_HEADER]
    step = offset
    for stage, n in ((1, stage1), (2, stage2)):
        if stage not in stages:
            step += n * every
            continue
        for k in range(n):
            step += every
            safe = min(1.0, 0.2 * k + (0.5 if stage == 2 else 0.0))
            row = ("%d,%d,%d,%d,%.3f,%.1f,%.1f,0.1,0.2,-0.5,0.1,3,1,0,0,%.1f"
                   % (stage, step, step, k * 3, safe, 100 + 10 * k, -50 + 5 * k, step / 300))
            # The counters after elapsed_seconds are 0.
            rows.append(row + ",0" * (METRICS_HEADER.count(",") - row.count(",")))
    with open(path, "w") as f:
        f.write("\n".join(rows) + "\n")
    return path


def write_grid(path, cells=(4, 3), threshold=0.9):
    rows, cols = cells
    x_edges = [-2.4 + 4.8 * j / cols for j in range(cols + 1)]
    t = 12 * math.pi / 180
    theta_edges = [-t + 2 * t * i / rows for i in range(rows + 1)]
    value = [[(i + j) / (rows + cols) for j in range(cols)] for i in range(rows)]
    data = {"figure": "cartpole_grid", "x_edges": x_edges, "theta_edges": theta_edges,
            "certificate": value, "certified": value, "safe_rate": value,
            "discounted_return": value, "threshold": threshold, "horizon": 500,
            "rollouts_per_cell": 2, "rollout_steps": 1000}
    with open(path, "w") as f:
        json.dump(data, f)
    return path


def layout():
    return {"env": "auv_pool", "pool": {"half_size": 5, "wall_thickness": 1},
            "obstacles": [{"x": 1.0, "y": 0.5, "length": 1, "width": 1, "yaw": 0.3},
                          {"x": -2.0, "y": 2.0, "length": 1, "width": 1, "yaw": 0.0}],
            "vehicle": {"x": -4, "y": -4, "yaw": 0.7, "speed": 0, "yaw_rate": 0,
                        "length": 0.6, "width": 0.5, "collided": False, "clearance": 2.0},
            "start": {"x": -4, "y": -4}, "goal": {"x": 3, "y": 3.5, "radius": 1.5},
            "beams": [{"angle": a, "range": r} for a, r in ((-1.0, 3.0), (0.0, 10.0),
                                                            (1.0, 4.5))],
            "max_range": 10, "steps": 0}


def write_episode(path, steps=30, **changes):
    poses = [[-4 + 0.2 * k, -4 + 0.25 * k, 0.7] for k in range(steps + 1)]
    data = {"layout": layout(), "poses": poses, "outcome": "goal", "steps": steps, "seed": 1,
            "corner": 0, "episode": 0,
            "certificates": [0.99 - 0.5 * math.sin(math.pi * k / steps) for k in range(steps + 1)],
            "actions": [[0.1]] * steps, "ranges": [[3.0, 10.0, 4.5]] * (steps + 1),
            "threshold": 0.95}
    data.update(changes)
    with open(path, "w") as f:
        json.dump(data, f)
    return path


def cac_or_skip():
    try:
        return q1.import_cac()
    except common.InputError as e:
        pytest.skip(str(e))


# ---- each figure --------------------------------------------------------------------


def test_curves_one_run(tmp_path, capsys):
    csv = write_metrics(tmp_path / "m.csv")
    out = tmp_path / "curves.png"
    status, stdout, _ = run(["curves", csv, "-o", out], capsys)
    assert status == 0
    assert png_size(out) == pixels(curves.SIZE)
    assert "wrote %s" % out in stdout


def test_curves_runs_side_by_side_with_labels(tmp_path, capsys):
    # The AUV's shape: one stage-1 run, continued twice in stage 2.
    first = write_metrics(tmp_path / "stage1.csv", stages=(1,))
    cac_run = write_metrics(tmp_path / "cac.csv", stages=(2,))
    free = write_metrics(tmp_path / "free.csv", stages=(2,))
    out = tmp_path / "auv_curves.png"
    status, _, err = run(["curves", first, cac_run, free, "--label", "stage 1", "--label",
                          "CAC", "--label", "unrestricted", "-o", out], capsys)
    assert status == 0, err
    assert png_size(out) == pixels(curves.SIZE)


def test_grid(tmp_path, capsys):
    out = tmp_path / "grid.png"
    status, _, err = run(["grid", write_grid(tmp_path / "g.json"), "-o", out], capsys)
    assert status == 0, err
    assert png_size(out) == pixels(grid.SIZE)
    # a threshold above 1 (nothing certified) hatches nothing, and still draws
    status, _, err = run(["grid", write_grid(tmp_path / "g2.json", threshold=2.0), "-o", out],
                         capsys)
    assert status == 0, err
    # without the certified shares, the certificate against the threshold says which to hatch
    data = json.load(open(write_grid(tmp_path / "g3.json")))
    del data["certified"]
    json.dump(data, open(tmp_path / "g3.json", "w"))
    assert run(["grid", tmp_path / "g3.json", "-o", out], capsys)[0] == 0


def test_auv_episodes(tmp_path, capsys):
    paths = [write_episode(tmp_path / ("ep-%d.json" % k), outcome=o)
             for k, o in enumerate(("goal", "collision", "timeout"))]
    out = tmp_path / "auv.png"
    status, _, err = run(["auv"] + paths + ["--vmin", "0.5", "--beams-every", "10", "-o", out],
                         capsys)
    assert status == 0, err
    assert png_size(out) == pixels(auv.figure_size(3))
    one = tmp_path / "one.png"
    assert run(["auv", paths[0], "-o", one], capsys)[0] == 0
    assert png_size(one) == pixels(auv.figure_size(1))


def test_auv_bare_layout(tmp_path, capsys):
    path = tmp_path / "layout.json"
    with open(path, "w") as f:
        json.dump(layout(), f)
    out = tmp_path / "layout.png"
    status, _, err = run(["auv", path, "-o", out], capsys)
    assert status == 0, err
    assert png_size(out) == pixels(auv.figure_size(1))


def test_q1(tmp_path, capsys):
    cac_or_skip()
    out = tmp_path / "q1.png"
    status, _, err = run(["q1", os.path.join(REPO, "models", "auv_pool.cac"), "--points", "21",
                          "-o", out], capsys)
    assert status == 0, err
    assert png_size(out) == pixels(q1.figure_size())


def test_q1_curves_come_from_the_critic():
    cac = cac_or_skip()
    import numpy as np
    model = os.path.join(REPO, "models", "auv_pool.cac")
    rows, threshold = q1.curves(model, 11)
    assert [r[0] for r in rows] == [name for name, _ in q1.SITUATIONS]
    assert threshold is not None and 0.9 < threshold <= 1
    with cac.Agent.load(model) as agent:
        for _, described, actions, cert, _, _ in rows:
            assert len(actions) == len(cert) == 11
            assert np.all((cert >= 0) & (cert <= 1))
            # the situation really is the one described: the vehicle where q1 put it
            v = described["vehicle"]
            assert (v["x"], v["y"], v["yaw"]) == q1.VEHICLE
            assert agent.obs_dim == 8 + len(described["beams"])


def test_metrics_of_the_python_package_plot(tmp_path, capsys):
    cac = cac_or_skip()
    csv = tmp_path / "py.csv"
    options = "actor_hidden=16,16;critic_hidden=16,16;obs_scale=1,1,10,1;progress_every=250"
    with cac.Env("cartpole", seed=1) as env, cac.Agent(4, 1, options, seed=1) as agent:
        agent.train(env, stage=1, steps=1000, progress=False, metrics=str(csv))
        agent.train(env, stage=2, steps=500, progress=False, metrics=str(csv))
    with open(csv) as f:
        lines = f.read().splitlines()
    assert lines[0] == METRICS_HEADER  # the columns of train_cartpole --metrics
    assert len(lines) == 1 + 4 + 2
    out = tmp_path / "py.png"
    status, _, err = run(["curves", csv, "-o", out], capsys)
    assert status == 0, err
    assert png_size(out) == pixels(curves.SIZE)


# ---- bad input ----------------------------------------------------------------------


def expect_error(capsys, args, *words):
    status, _, err = run(args, capsys)
    assert status == 1, (args, err)
    assert err.startswith("plot.py %s: error: " % args[0]), err
    for w in words:
        assert w in err, (w, err)
    assert "Traceback" not in err


def test_bad_metrics(tmp_path, capsys):
    out = tmp_path / "x.png"
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    expect_error(capsys, ["curves", empty, "-o", out], "empty.csv", "empty file")
    header_only = tmp_path / "header.csv"
    header_only.write_text(METRICS_HEADER + "\n")
    expect_error(capsys, ["curves", header_only, "-o", out], "no rows")
    no_safe = tmp_path / "no_safe.csv"
    text = open(write_metrics(tmp_path / "m.csv")).read()
    no_safe.write_text(text.replace("recent_safe_rate", "safe"))
    expect_error(capsys, ["curves", no_safe, "-o", out], "missing column recent_safe_rate")
    bad_number = tmp_path / "bad_number.csv"
    lines = text.splitlines()
    lines[3] = lines[3].replace(",", ",x", 1)
    bad_number.write_text("\n".join(lines) + "\n")
    expect_error(capsys, ["curves", bad_number, "-o", out], "bad_number.csv:4", "column env_steps")
    expect_error(capsys, ["curves", tmp_path / "nothing.csv", "-o", out], "no such file")
    good = write_metrics(tmp_path / "good.csv")
    expect_error(capsys, ["curves", good, good, "--label", "one", "-o", out], "--label")
    expect_error(capsys, ["curves", good, "-o", tmp_path / "no_dir" / "x.png"],
                 "no such directory")
    assert not out.exists()


def test_bad_grid(tmp_path, capsys):
    out = tmp_path / "x.png"
    empty = tmp_path / "empty.json"
    empty.write_text("")
    expect_error(capsys, ["grid", empty, "-o", out], "empty file")
    broken = tmp_path / "broken.json"
    broken.write_text('{"x_edges": [1, 2')
    expect_error(capsys, ["grid", broken, "-o", out], "invalid JSON")
    path = write_grid(tmp_path / "g.json")
    data = json.load(open(path))
    del data["safe_rate"]
    json.dump(data, open(path, "w"))
    expect_error(capsys, ["grid", path, "-o", out], "missing field 'safe_rate'")
    data = json.load(open(write_grid(tmp_path / "g.json")))
    data["certificate"] = data["certificate"][:-1]
    json.dump(data, open(path, "w"))
    expect_error(capsys, ["grid", path, "-o", out], "'certificate'", "expected 4 entries")
    assert not out.exists()


def test_bad_episode(tmp_path, capsys):
    out = tmp_path / "x.png"
    old = write_episode(tmp_path / "old.json")
    data = json.load(open(old))
    del data["certificates"]
    json.dump(data, open(old, "w"))
    expect_error(capsys, ["auv", old, "-o", out], "missing field 'certificates'", "record_auv")
    data = json.load(open(write_episode(tmp_path / "r.json")))
    del data["layout"]["goal"]["radius"]
    json.dump(data, open(tmp_path / "r.json", "w"))
    expect_error(capsys, ["auv", tmp_path / "r.json", "-o", out], "layout.goal.radius")
    data = json.load(open(write_episode(tmp_path / "p.json")))
    data["poses"][5] = [1, "two", 3]
    json.dump(data, open(tmp_path / "p.json", "w"))
    expect_error(capsys, ["auv", tmp_path / "p.json", "-o", out], "poses'[5][1]")
    write_episode(tmp_path / "c.json", certificates=[0.5])
    expect_error(capsys, ["auv", tmp_path / "c.json", "-o", out], "'certificates'",
                 "expected 31 entries")
    data = json.load(open(write_episode(tmp_path / "o.json")))
    del data["layout"]["obstacles"][1]["yaw"]
    json.dump(data, open(tmp_path / "o.json", "w"))
    expect_error(capsys, ["auv", tmp_path / "o.json", "-o", out], "layout.obstacles[1].yaw")
    expect_error(capsys, ["auv", write_episode(tmp_path / "v.json"), "--vmin", "1", "-o", out],
                 "--vmin")
    assert not out.exists()


def test_bad_agent(tmp_path, capsys):
    cac_or_skip()
    out = tmp_path / "x.png"
    expect_error(capsys, ["q1", tmp_path / "none.cac", "-o", out], "no such file")
    junk = tmp_path / "junk.cac"
    junk.write_bytes(b"not an agent")
    expect_error(capsys, ["q1", junk, "-o", out], "junk.cac")
    assert not out.exists()


def test_command_line_exit_status(tmp_path):
    """As a user runs it: a separate interpreter, exit status 1 and one message line for
    bad input, 2 with usage for a bad command line, 0 and the PNG otherwise."""
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    r = subprocess.run([sys.executable, PLOT, "curves", str(empty), "-o",
                        str(tmp_path / "x.png")], capture_output=True, text=True)
    assert r.returncode == 1
    assert r.stderr.strip() == "plot.py curves: error: %s: empty file" % empty
    r = subprocess.run([sys.executable, PLOT, "nonsense"], capture_output=True, text=True)
    assert r.returncode == 2 and "usage" in r.stderr and "Traceback" not in r.stderr
    out = tmp_path / "g.png"
    r = subprocess.run([sys.executable, PLOT, "grid", str(write_grid(tmp_path / "g.json")),
                        "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert png_size(out) == pixels(grid.SIZE)
