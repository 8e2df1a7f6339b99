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

run() { "$bin" --dir "$dir" --episodes 3 --checkpoint-every 150 --options "$fast" "$@"; }
run --variant stage1 --steps 300 >"$dir/stage1.out"
run --variant cac --steps 300 >"$dir/cac.out"
run --variant to0.5 --steps 300 >"$dir/to.out"
for v in stage1 cac to0.5; do
    [[ -f "$dir/$v.result" && -f "$dir/$v.final.cac" && -f "$dir/$v.ckpt.cac" ]] ||
        fail "$v left no result, final agent or checkpoint"
done
grep -q "restrict" "$dir/cac.out" || fail "cac printed no progress"
# A finished variant is not trained again.
run --variant cac --steps 300 | grep -q "already done" || fail "a finished variant ran again"

# The report: every present variant, one CSV row each, the Markdown table.
"$bin" --dir "$dir" --report >"$dir/report.out"
[[ $(wc -l <"$dir/table2.csv") -eq 4 ]] || fail "table2.csv should have a header and 3 rows"
grep -q "^| CAC | " "$dir/table2.md" || fail "no CAC row in table2.md"
grep -q "^| stage 1 only | " "$dir/table2.md" || fail "no stage-1 row in table2.md"
grep -q "^| T-O(0.5) | " "$dir/table2.md" || fail "no T-O(0.5) row in table2.md"
ls "$dir"/*.tmp 2>/dev/null && fail "temporary files left behind"

# Resume: drop the result, ask for more steps; training continues from the checkpoint.
rm "$dir/cac.result" "$dir/cac.final.cac"
run --variant cac --steps 450 >"$dir/cac2.out"
grep -q "resuming from .*cac.ckpt.cac at 300 steps" "$dir/cac2.out" || fail "no resume at 300"
grep -q "^cac,CAC,450," "$dir/cac.result" || fail "the resumed result is not for 450 steps"

# --stage2-options reach the stage-2 agent (its checkpoint keeps them); a key that cannot
# change on a live agent is refused, naming it.
run --variant unrestricted --steps 150 --stage2-options "safety_gradient=critic" \
    >"$dir/unr.out"
grep -q "stage-2 options 'safety_gradient=critic'" "$dir/unr.out" || fail "options not echoed"
grep -q "safety_gradient=critic" "$dir/unrestricted.final.cac" ||
    fail "the stage-2 agent does not carry safety_gradient=critic"
rm -f "$dir/unrestricted".*
if run --variant unrestricted --steps 150 --stage2-options "gamma=0.5" >/dev/null \
    2>"$dir/err3.txt"; then
    fail "a key fixed at creation was accepted as a stage-2 option"
fi
grep -q "gamma" "$dir/err3.txt" || fail "the message does not name the key"

# Bad use is refused with a message.
if "$bin" --dir "$dir" --variant bogus 2>"$dir/err.txt"; then fail "unknown variant accepted"; fi
grep -q "bogus" "$dir/err.txt" || fail "the message does not name the variant"
rm -rf "$dir/empty" && mkdir "$dir/empty"
if "$bin" --dir "$dir/empty" --variant unrestricted --steps 10 2>"$dir/err2.txt" >/dev/null; then
    fail "stage 2 without stage 1 accepted"
fi
grep -q "stage 1" "$dir/err2.txt" || fail "the message does not say stage 1 is missing"
echo "test_table2: ok"
