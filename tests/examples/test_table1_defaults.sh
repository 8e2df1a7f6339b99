#!/usr/bin/env bash
# The Table I grid runner end to end at a tiny budget: two seeds of one row, the table, and a
# second call that finds every run done and trains nothing; then --checkpoint, and the grid
# continuing a stopped run with CHECKPOINT_EVERY.
#   test_table1_defaults.sh BUILD_DIR WORK_DIR
set -euo pipefail
build=$1
dir=$2
script="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../experiments" && pwd)/table1_defaults.sh"
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
enter_fresh_dir "$dir"
export SEEDS="1 2" ROWS=300 STAGE2=400 JOBS=2 OPTIONS="warmup=100;batch=16"
bash "$script" "$build" "$dir/grid" >"$dir/first.out"
for s in 1 2; do
    [[ $(grep -c ",300,stage1,0,\|,300,stage2_mid,200,\|,300,stage2_end,400," \
        "$dir/grid/s${s}_300.csv") -eq 3 ]] || fail "seed $s has not its three evaluations"
    grep -q "^| 300 | $s | [0-9]*% | " "$dir/first.out" || fail "no table row for seed $s"
done
grep -q "^| 300 | mean of 2 |" "$dir/first.out" || fail "no mean row"
[[ ! -e "$dir/grid/s1_300.csv.part" ]] || fail "a partial file was left"
# A finished run is not trained again: its file keeps its contents and time.
before=$(stat -c %Y.%s "$dir/grid/s1_300.csv")
sleep 1
bash "$script" "$build" "$dir/grid" >"$dir/second.out"
[[ $(stat -c %Y.%s "$dir/grid/s1_300.csv") == "$before" ]] || fail "a finished run ran again"
cmp -s "$dir/first.out" "$dir/second.out" || fail "the table changed on resume"

# --checkpoint: a run of stage 1 alone, then the same run with its stage 2, continued from the
# first's file. The resumed run prints stage 1's line again with the same figures (the file
# holds the agent it evaluated), then stage 2's two lines, and says where it resumed.
prog="$build/experiments/table1_defaults"
ck="$dir/ck.cac"
args=(--seed 3 --stage1 300 --episodes 2 --options "warmup=100;batch=16" --checkpoint "$ck"
      --checkpoint-every 100)
"$prog" "${args[@]}" --stage2 0 >"$dir/ck1.csv"
[[ -f $ck ]] || fail "no checkpoint was written"
"$prog" "${args[@]}" --stage2 400 >"$dir/ck2.csv" 2>"$dir/ck2.err"
grep -q "resuming from $ck at 300 steps" "$dir/ck2.err" || fail "the run did not resume at 300"
[[ $(wc -l <"$dir/ck2.csv") -eq 3 ]] || fail "the resumed run printed $(wc -l <"$dir/ck2.csv") lines"
[[ $(head -1 "$dir/ck1.csv" | cut -d, -f1-10) == $(head -1 "$dir/ck2.csv" | cut -d, -f1-10) ]] ||
    fail "stage 1's line changed on resume"
grep -q "^3,300,stage2_mid,200,.*" "$dir/ck2.csv" || fail "no stage2_mid line"
grep -q "^3,300,stage2_end,400,.*" "$dir/ck2.csv" || fail "no stage2_end line"
# A finished file: nothing left to train, the last line again.
"$prog" "${args[@]}" --stage2 400 >"$dir/ck3.csv"
[[ $(cat "$dir/ck3.csv" | cut -d, -f1-10) == $(tail -1 "$dir/ck2.csv" | cut -d, -f1-10) ]] ||
    fail "a finished checkpoint trained again or printed another line"

# The grid with CHECKPOINT_EVERY, continuing a run cut just after stage 1's line: its
# checkpoint and a part file are where such a stop leaves them (the part's line marked, so
# the test sees which copy is kept). The finished file has each phase once, stage 1's the
# resumed run's, which reports the same figures again.
mkdir -p "$dir/grid_ck"
"$prog" --seed 3 --stage1 300 --stage2 0 --options "$OPTIONS" --checkpoint-every 100 \
    --checkpoint "$dir/grid_ck/s3_300.ckpt.cac" >"$dir/stage1_only.csv"
head -1 "$dir/stage1_only.csv" >"$dir/stage1_line.csv"
sed 's/,[0-9]*$/,99999/' "$dir/stage1_line.csv" >"$dir/grid_ck/s3_300.csv.part"
SEEDS=3 CHECKPOINT_EVERY=100 bash "$script" "$build" "$dir/grid_ck" >"$dir/grid_ck.out"
f="$dir/grid_ck/s3_300.csv"
[[ $(cut -d, -f3 "$f" | tr '\n' ' ') == "stage1 stage2_mid stage2_end " ]] ||
    fail "the continued grid run has not its three phases once each: $(cat "$f")"
[[ $(head -1 "$f" | cut -d, -f11) != 99999 ]] || fail "the grid kept the part's line, not the last"
[[ $(head -1 "$f" | cut -d, -f1-10) == $(cut -d, -f1-10 "$dir/stage1_line.csv") ]] ||
    fail "stage 1's figures changed on resume"
[[ ! -e $f.part && ! -e $dir/grid_ck/s3_300.ckpt.cac ]] ||
    fail "a finished run left its part or checkpoint"
grep -q "^| 300 | 3 | " "$dir/grid_ck.out" || fail "no table row for the continued run"
