#!/usr/bin/env bash
# The Table II runner end to end at a tiny budget: stage 1, a stage-2 variant continuing it,
# a trade-off baseline, the report; then a resume from a checkpoint.
#   test_table2.sh TABLE2_BINARY WORK_DIR
set -euo pipefail
bin=$1
dir=$2
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
enter_fresh_dir "$dir"
fast="warmup=100;batch=16;buffer=2000"

# run_in DIR ARGS...: the runner at the tiny budget in DIR (a later flag overrides these).
run_in() {
    local d=$1
    shift
    "$bin" --dir "$d" --episodes 3 --validation-episodes 2 --checkpoint-every 150 \
        --options "$fast" "$@"
}
run() { run_in "$dir" "$@"; }
# has_keys V KEY...: V's saved agent carries every option KEY (key=value).
has_keys() {
    local v=$1 key
    shift
    for key in "$@"; do
        grep -aq "$key;" "$dir/$v.final.cac" || fail "$v has not $key"
    done
}
# has_row V LABEL: the report gives V a row of its own, LABEL; then V's files go.
has_row() {
    "$bin" --dir "$dir" --report >/dev/null
    grep -q "^| $2 | " "$dir/table2.md" || fail "no $1 row in table2.md"
    rm -f "$dir/$1".*
}
# gate_tests FILE: the gate_tests column of a metrics CSV's last row.
gate_tests() {
    awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "gate_tests") c = i }
             END { print $c }' "$1"
}
run --variant stage1 --steps 300 >"$dir/stage1.out"
run --variant cac --steps 300 >"$dir/cac.out"
run --variant to0.5 --steps 300 >"$dir/to.out"
for v in stage1 cac to0.5; do
    [[ -f "$dir/$v.result" && -f "$dir/$v.final.cac" && -f "$dir/$v.ckpt.cac" ]] ||
        fail "$v left no result, final agent or checkpoint"
    # Snapshot selection: validated at each checkpoint (150 and 300), one kept, and the result
    # line carries it: validation seed 2001, 2 episodes, a checkpoint's step, its evaluation.
    out="$dir/${v/to0.5/to}.out"
    [[ $(grep -c "^\[$v\] validation at \(150\|300\) steps" "$out") -eq 2 ]] ||
        fail "$v was not validated at both checkpoints"
    [[ -f "$dir/$v.best.cac" ]] || fail "$v kept no snapshot"
    awk -F, 'NF != 21 || $14 != 2001 || $15 != 2 || ($16 != 150 && $16 != 300) || $21 != "" {
             exit 1 }' \
        "$dir/$v.result" || fail "$v's result has no selected snapshot: $(cat "$dir/$v.result")"
done
# Agents made by the runner take a gradient step after every 4th environment step unless told
# otherwise; the stage-2 variants keep stage 1's setting.
grep -q "steps per update 4 (at creation)" "$dir/stage1.out" || fail "no steps per update printed"
for v in stage1 cac to0.5; do
    grep -aq "steps_per_update=4;" "$dir/$v.final.cac" || fail "$v does not update every 4th step"
done
mkdir -p "$dir/spu"
run_in "$dir/spu" --variant to0.25 --steps 150 --steps-per-update 1 >/dev/null
grep -aq "steps_per_update=1;" "$dir/spu/to0.25.final.cac" || fail "--steps-per-update 1 ignored"
# The first validation is always kept; the result names the last snapshot printed as kept.
grep -q "validation at 150 steps: .*(kept)" "$dir/cac.out" || fail "the first snapshot not kept"
kept=$(grep "(kept)" "$dir/cac.out" | tail -1 | sed 's/.*validation at \([0-9]*\) steps.*/\1/')
[[ $(cut -d, -f16 "$dir/cac.result") == "$kept" ]] || fail "the result names another snapshot"
grep -q "restrict" "$dir/cac.out" || fail "cac printed no progress"
# A finished variant is not trained again.
run --variant cac --steps 300 | grep -q "already done" || fail "a finished variant ran again"

# The report: every present variant, one CSV row each, the Markdown table.
"$bin" --dir "$dir" --report >"$dir/report.out"
[[ $(wc -l <"$dir/table2.csv") -eq 4 ]] || fail "table2.csv should have a header and 3 rows"
grep -q "^| CAC | " "$dir/table2.md" || fail "no CAC row in table2.md"
grep -q "^| stage 1 only | " "$dir/table2.md" || fail "no stage-1 row in table2.md"
grep -q "^| T-O(0.5) | " "$dir/table2.md" || fail "no T-O(0.5) row in table2.md"
grep -q "selected at step" "$dir/table2.md" || fail "no selected-snapshot columns in table2.md"
awk -F, 'NF != 21 { exit 1 }' "$dir/table2.csv" || fail "table2.csv rows are not 21 fields"
ls "$dir"/*.tmp 2>/dev/null && fail "temporary files left behind"

# Resume: drop the result, ask for more steps; training continues from the checkpoint.
rm "$dir/cac.result" "$dir/cac.final.cac"
run --variant cac --steps 450 >"$dir/cac2.out"
grep -q "resuming from .*cac.ckpt.cac at 300 steps" "$dir/cac2.out" || fail "no resume at 300"
grep -q "^cac,CAC,450," "$dir/cac.result" || fail "the resumed result is not for 450 steps"
# The resumed run scores its kept snapshot again, validates the checkpoint it resumed from,
# then goes on.
grep -q "^\[cac\] best snapshot so far: validation" "$dir/cac2.out" || fail "kept snapshot not rescored"
grep -q "validation at 300 steps" "$dir/cac2.out" || fail "the resumed checkpoint not validated"
grep -q "validation at 450 steps" "$dir/cac2.out" || fail "the resumed run did not validate"
# The metrics: a row at the end of each 150-step chunk, its steps rising once through the
# resume (150, 300, then 450 past stage 1's 300), the columns of example_util.h.
head -1 "$dir/cac.metrics.csv" |
    grep -q "^stage,env_steps,.*,check_backtracks,check_rejected,gate_tests,gate_rejections$" ||
    fail "cac.metrics.csv has no header"
awk -F, 'NR > 1 { if ($1 != 2 || NF != 20 || $2 <= last) exit 1; last = $2; n++ }
         END { exit !(n == 3 && last == 750) }' "$dir/cac.metrics.csv" ||
    fail "cac.metrics.csv rows are not 3 rising stage-2 rows to 750: $(cat "$dir/cac.metrics.csv")"
ls "$dir"/*.metrics.part 2>/dev/null && fail "a metrics part file left behind"
# A resume onto a curve of other columns (an older build's) is refused before anything
# changes: checkpoint, kept snapshot and curve stay as they were.
mv "$dir/cac.result" "$dir/cac.result.kept"
mv "$dir/cac.final.cac" "$dir/cac.final.kept"
sed -i '1s/,gate_tests,gate_rejections$//' "$dir/cac.metrics.csv"
sums=$(cat "$dir/cac.ckpt.cac" "$dir/cac.best.cac" "$dir/cac.metrics.csv" | md5sum)
if run --variant cac --steps 600 >/dev/null 2>"$dir/err_metrics.txt"; then
    fail "a resume appended to a curve of other columns"
fi
grep -q "cac.metrics.csv' has other columns" "$dir/err_metrics.txt" ||
    fail "the refusal does not name the curve: $(cat "$dir/err_metrics.txt")"
[[ $(cat "$dir/cac.ckpt.cac" "$dir/cac.best.cac" "$dir/cac.metrics.csv" | md5sum) == "$sums" ]] ||
    fail "the refused resume changed its files"
[[ ! -f "$dir/cac.result" ]] || fail "the refused resume wrote a result"
mv "$dir/cac.result.kept" "$dir/cac.result"
mv "$dir/cac.final.kept" "$dir/cac.final.cac"

# Validation does not disturb training: without it, the same run saves the same agent; and a
# result without a selected snapshot still makes a table (empty fields, "-").
mkdir -p "$dir/novalid"
run_in "$dir/novalid" --validation-episodes 0 --variant stage1 --steps 300 >"$dir/novalid.out"
cmp -s "$dir/novalid/stage1.final.cac" "$dir/stage1.final.cac" ||
    fail "validating changed what stage 1 trained"
[[ ! -f "$dir/novalid/stage1.best.cac" ]] || fail "a snapshot kept with selection off"
awk -F, 'NF != 14 { exit 1 }' "$dir/novalid/stage1.result" || fail "selection off: 14 fields"
"$bin" --dir "$dir/novalid" --report >/dev/null
grep -q "^| stage 1 only | .* | - | - | - | - | " "$dir/novalid/table2.md" ||
    fail "a result without selection is not shown as -"

# --stage2-options reach the stage-2 agent (its checkpoint keeps them); a key that cannot
# change on a live agent is refused, naming it.
run --variant unrestricted --steps 150 --stage2-options "safety_gradient=critic" \
    >"$dir/unr.out"
grep -q "stage-2 options 'safety_gradient=critic'" "$dir/unr.out" || fail "options not echoed"
grep -q "safety_gradient=critic" "$dir/unrestricted.final.cac" ||
    fail "the stage-2 agent does not carry safety_gradient=critic"
[[ $(cat "$dir/unrestricted.stage2") == "safety_gradient=critic" ]] ||
    fail "DIR/V.stage2 does not record the options: $(cat "$dir/unrestricted.stage2")"
# A resume in other stage-2 options is refused (the checkpoint keeps its own), files unchanged.
mv "$dir/unrestricted.result" "$dir/unrestricted.result.kept"
sums=$(cat "$dir/unrestricted.ckpt.cac" "$dir/unrestricted.stage2" | md5sum)
if run --variant unrestricted --steps 300 >/dev/null 2>"$dir/err_s2.txt"; then
    fail "a resume in other stage-2 options ran"
fi
grep -q "stage2-options '' is not that of the run it resumes 'safety_gradient=critic'" \
    "$dir/err_s2.txt" || fail "the refusal does not name both: $(cat "$dir/err_s2.txt")"
[[ $(cat "$dir/unrestricted.ckpt.cac" "$dir/unrestricted.stage2" | md5sum) == "$sums" &&
    ! -e "$dir/unrestricted.result" ]] || fail "the refused resume changed its files"
if run --variant unrestricted --stage2-options $'a=1\nb=2' >/dev/null 2>"$dir/err_nl.txt"; then
    fail "a line break in --stage2-options accepted"
fi
grep -q "stage2-options" "$dir/err_nl.txt" || fail "the message does not name --stage2-options"
rm -f "$dir/unrestricted".*
if run --variant unrestricted --steps 150 --stage2-options "gamma=0.5" >/dev/null \
    2>"$dir/err3.txt"; then
    fail "a key fixed at creation was accepted as a stage-2 option"
fi
grep -q "gamma" "$dir/err3.txt" || fail "the message does not name the key"

# cac_anchor continues the same stage 1 with the anchor on top of cac's restriction, and the
# report gives it its own row.
run --variant cac_anchor --steps 150 >/dev/null
grep -aq "restrict=zero;" "$dir/cac_anchor.final.cac" || fail "cac_anchor is not restricted"
grep -aq "restrict_anchor=10;" "$dir/cac_anchor.final.cac" || fail "cac_anchor has no anchor"
grep -aq "restrict_anchor=0;" "$dir/cac.final.cac" || fail "cac has an anchor"
has_row cac_anchor "CAC + anchor 10"
# cac_gate: the same restriction with the collision gate, its own row too.
run --variant cac_gate --steps 150 >/dev/null
has_keys cac_gate stage2_gate=200 stage2_gate_every=1000 stage2_gate_failure=collision
grep -aq "stage2_gate=0;" "$dir/cac.final.cac" || fail "cac has a gate"
# The gate ran: one counted test, at the call's last step (the first measurement is not one).
tests=$(gate_tests "$dir/cac_gate.metrics.csv")
[ "$tests" = 1 ] || fail "cac_gate's metrics say $tests gate tests, not 1"
grep -aq "restrict=zero;" "$dir/cac_gate.final.cac" || fail "cac_gate is not restricted"
has_row cac_gate "CAC + gate"
# cac_floor: cac_gate with the stage-1 floor. Its one call is given stage 1's actor itself, so
# the floor compares nothing: one counted test again.
run --variant cac_floor --steps 150 >/dev/null
has_keys cac_floor stage2_gate=200 stage2_gate_failure=collision stage2_gate_floor=stage1
tests=$(gate_tests "$dir/cac_floor.metrics.csv")
[ "$tests" = 1 ] || fail "cac_floor's metrics say $tests gate tests, not 1"
has_row cac_floor "CAC + gate + floor"
# cac_halve: cac_gate with two halvings of a failed step; its options are in the saved agent.
run --variant cac_halve --steps 150 >/dev/null
has_keys cac_halve stage2_gate=200 stage2_gate_failure=collision stage2_gate_backtracks=2
has_row cac_halve "CAC + gate + halving"

# A run that starts over ignores a snapshot an earlier run left: its first is kept.
mkdir -p "$dir/stale"
cp "$dir/stage1.best.cac" "$dir/stale/"
run_in "$dir/stale" --variant stage1 --steps 150 >"$dir/stale.out"
grep -q "best snapshot so far" "$dir/stale.out" && fail "a fresh run used an old snapshot"
grep -q "validation at 150 steps: .*(kept)" "$dir/stale.out" || fail "the first was not kept"
[[ $(cut -d, -f16 "$dir/stale/stage1.result") == 150 ]] || fail "the fresh run names another step"

# The environment options end the result line and get a column of the report; a stage 2
# in another environment than its stage 1 is refused before it trains, naming both.
mkdir -p "$dir/env"
run_in "$dir/env" --variant stage1 --steps 150 --env-options "action_repeat=2" >/dev/null
awk -F, 'NF != 21 || $21 != "action_repeat=2" { exit 1 }' "$dir/env/stage1.result" ||
    fail "the result does not end with the env options: $(cat "$dir/env/stage1.result")"
"$bin" --dir "$dir/env" --report >/dev/null
grep -q "^| stage 1 only | .* | action_repeat=2 |$" "$dir/env/table2.md" ||
    fail "no env options column in table2.md"
awk -F, 'NR > 1 && (NF != 21 || $21 != "action_repeat=2") { exit 1 }' "$dir/env/table2.csv" ||
    fail "table2.csv does not end with the env options"
if run_in "$dir/env" --variant cac --steps 150 >/dev/null 2>"$dir/err_env.txt"; then
    fail "a stage 2 ran in another environment than its stage 1"
fi
grep -q "env-options '' is not stage 1's 'action_repeat=2'" "$dir/err_env.txt" ||
    fail "the refusal does not name both: $(cat "$dir/err_env.txt")"
[[ ! -e "$dir/env/cac.ckpt.cac" ]] || fail "the refused stage 2 saved a checkpoint"
# So is a resume in another environment than the run began in (DIR/V.env), files unchanged.
mv "$dir/env/stage1.result" "$dir/env/stage1.result.kept"
sums=$(cat "$dir/env/stage1.ckpt.cac" "$dir/env/stage1.env" | md5sum)
if run_in "$dir/env" --variant stage1 --steps 300 >/dev/null 2>"$dir/err_resume.txt"; then
    fail "a resume in another environment ran"
fi
grep -q "env-options '' is not that of the run it resumes 'action_repeat=2'" \
    "$dir/err_resume.txt" || fail "the resume's refusal: $(cat "$dir/err_resume.txt")"
[[ $(cat "$dir/env/stage1.ckpt.cac" "$dir/env/stage1.env" | md5sum) == "$sums" &&
    ! -e "$dir/env/stage1.result" ]] || fail "the refused resume changed its files"
mv "$dir/env/stage1.result.kept" "$dir/env/stage1.result"
# A stage-1 line of an older runner (20 fields, no stage1.env) does not say its environment:
# a stage 2 goes on, and the report says "unknown".
mkdir -p "$dir/legacy"
cp "$dir/stage1.final.cac" "$dir/legacy/"
sed 's/,[^,]*$//' "$dir/stage1.result" >"$dir/legacy/stage1.result"
awk -F, 'NF != 20 { exit 1 }' "$dir/legacy/stage1.result" || fail "no 20-field line made"
run_in "$dir/legacy" --variant unrestricted --steps 150 --env-options "action_repeat=2" \
    >/dev/null || fail "a stage 2 after an older stage-1 line was refused"
"$bin" --dir "$dir/legacy" --report >/dev/null
grep -q "^| stage 1 only | .* | unknown |$" "$dir/legacy/table2.md" ||
    fail "the older line's environment is not unknown: $(cat "$dir/legacy/table2.md")"
grep -q "^| unrestricted | .* | action_repeat=2 |$" "$dir/legacy/table2.md" ||
    fail "no unrestricted row with its environment"
if run --variant stage1 --env-options "a=1,b=2" 2>"$dir/err_comma.txt" >/dev/null; then
    fail "a comma in --env-options accepted"
fi
grep -q "env-options" "$dir/err_comma.txt" || fail "the message does not name --env-options"

# Bad use is refused with a message.
if "$bin" --dir "$dir" --variant bogus 2>"$dir/err.txt"; then fail "unknown variant accepted"; fi
grep -q "bogus" "$dir/err.txt" || fail "the message does not name the variant"
grep -q "stage1.*cac_halve" "$dir/err.txt" || fail "the message does not list the variants"
rm -rf "$dir/empty" && mkdir "$dir/empty"
if "$bin" --dir "$dir/empty" --variant unrestricted --steps 10 2>"$dir/err2.txt" >/dev/null; then
    fail "stage 2 without stage 1 accepted"
fi
grep -q "stage 1" "$dir/err2.txt" || fail "the message does not say stage 1 is missing"
echo "test_table2: ok"
