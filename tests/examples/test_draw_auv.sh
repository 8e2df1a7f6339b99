#!/usr/bin/env bash
# Smoke test of tools/record_auv and tools/draw_auv: record one episode per start
# corner with an untrained agent, draw them, check the JSON and the SVG, and check that
# draw_auv rejects bad input with a message.
#
# usage: test_draw_auv.sh RECORD_AUV DRAW_AUV PYTHON3 WORK_DIR
set -euo pipefail

record=$1
draw=$2
python=$3
work=$4

source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
enter_fresh_dir "$work"

# Short episodes keep the test fast; the agent needs no training (--untrained).
"$record" --untrained ep --corners --seed 3 --env-options "max_steps=400" > record.out
cat record.out
[ "$(grep -c 'corner' record.out)" -eq 4 ] || fail "record_auv printed no line per corner"

for k in 0 1 2 3; do
    [ -f "ep-$k.json" ] || fail "ep-$k.json missing"
    [ ! -e "ep-$k.json.tmp" ] || fail "ep-$k.json.tmp left behind"
done

"$python" - ep-0.json ep-1.json ep-2.json ep-3.json <<'PY'
import json, sys
for k, path in enumerate(sys.argv[1:]):
    with open(path) as f:
        d = json.load(f)
    for key in ("layout", "poses", "outcome", "steps", "seed"):
        assert key in d, f"{path}: no {key}"
    assert d["outcome"] in ("goal", "collision", "timeout"), d["outcome"]
    assert len(d["poses"]) == d["steps"] + 1, f"{path}: {len(d['poses'])} poses, steps {d['steps']}"
    assert all(len(p) == 3 for p in d["poses"]), path
    lay = d["layout"]
    assert lay["env"] == "auv_pool" and lay["steps"] == 0, path
    v = lay["vehicle"]
    assert d["poses"][0] == [v["x"], v["y"], v["yaw"]], f"{path}: first pose is not the reset pose"
    # start_corner=k: (-,-), (+,-), (+,+), (-,+)
    sx, sy = lay["start"]["x"], lay["start"]["y"]
    assert (sx > 0) == (k in (1, 2)) and (sy > 0) == (k >= 2), f"{path}: start {sx},{sy}"
    assert d["corner"] == k, path
    assert d["steps"] == 400 or d["outcome"] != "timeout", path
    # what tools/plot.py auv draws: V1 along the path, the actions, the beams of every state
    n = d["steps"] + 1
    assert len(d["certificates"]) == n and all(0 <= c <= 1 for c in d["certificates"]), path
    assert len(d["actions"]) == n - 1 and all(len(a) == 1 for a in d["actions"]), path
    beams = lay["beams"]
    assert len(d["ranges"]) == n and all(len(r) == len(beams) for r in d["ranges"]), path
    assert d["ranges"][0] == [b["range"] for b in beams], f"{path}: first ranges are not the reset's"
    assert all(0 <= r <= lay["max_range"] for rs in d["ranges"] for r in rs), path
    assert d["threshold"] is None, f"{path}: an untrained agent has no calibration"
print("episode files ok")
PY

"$draw" pics.svg ep-0.json ep-1.json ep-2.json ep-3.json
[ -f pics.svg ] || fail "pics.svg missing"
[ ! -e pics.svg.tmp ] || fail "pics.svg.tmp left behind"

count_panels() {
    "$python" - "$1" <<'PY'
import sys, xml.dom.minidom
doc = xml.dom.minidom.parse(sys.argv[1])  # raises on malformed XML
print(sum(1 for g in doc.getElementsByTagName("g") if g.getAttribute("class") == "panel"))
PY
}
panels=$(count_panels pics.svg) || fail "pics.svg is not well-formed XML"
[ "$panels" -eq 4 ] || fail "pics.svg has $panels panels, 4 expected"
grep -q 'class="path"' pics.svg || fail "no path drawn"
[ "$(grep -c 'class="obstacle"' pics.svg)" -eq 36 ] || fail "expected 4 x 9 obstacles"

# A bare describe JSON (the layout of an episode) draws one panel without a path.
"$python" -c 'import json, sys; json.dump(json.load(open("ep-0.json"))["layout"], sys.stdout)' \
    > layout.json
"$draw" layout.svg layout.json
panels=$(count_panels layout.svg) || fail "layout.svg is not well-formed XML"
[ "$panels" -eq 1 ] || fail "layout.svg has $panels panels, 1 expected"

# Bad input: nonzero exit, a message, and no output file.
expect_error() {  # expect_error PATTERN FILE
    local status=0
    "$draw" bad.svg "$2" 2> err.txt || status=$?
    cat err.txt
    [ "$status" -ne 0 ] || fail "draw_auv accepted $2"
    grep -q -- "$1" err.txt || fail "draw_auv's message for $2 lacks '$1'"
    [ ! -e bad.svg ] || fail "draw_auv wrote bad.svg for $2"
}
printf '{"layout": {"pool": [1, 2' > truncated.json
expect_error "invalid JSON" truncated.json
printf 'not json at all' > garbage.json
expect_error "invalid JSON" garbage.json
"$python" -c '
import json, sys
d = json.load(open("ep-1.json"))
del d["layout"]["goal"]["radius"]
json.dump(d, open("no_radius.json", "w"))
d = json.load(open("ep-1.json"))
d["poses"][5] = [1, "two", 3]
json.dump(d, open("bad_pose.json", "w"))
'
expect_error "layout.goal.radius" no_radius.json
expect_error "poses\[5\]\[1\]" bad_pose.json
expect_error "cannot open" does_not_exist.json

echo "test_draw_auv: ok"
