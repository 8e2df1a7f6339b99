#!/usr/bin/env bash
# The Table I grid runner end to end at a tiny budget: two seeds of one row, the table, and a
# second call that finds every run done and trains nothing; then --checkpoint, and the grid
# continuing a stopped run with CHECKPOINT_EVERY; --eval-every.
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

# --checkpoint, with small networks so that a run lasts a few seconds: a run killed part
# way, then the same command, which continues from the file. Wherever the kill landed, the
# second run prints exactly the phases at or after the step it resumed at (the checkpoint is
# saved before each evaluation), and a phase it repeats has the same figures.
prog="$build/experiments/table1_defaults"
fast="warmup=100;batch=16;actor_hidden=32,32;critic_hidden=32,32"
phases_of() { cut -d, -f3 "$@" | tr '\n' ' '; }  # a CSV's phases, space-separated
figures() { cut -d, -f1-12 "$@"; }                 # its lines without the seconds
# Starts PROG ARGS... with stdout to $1 and kills it once stage 1's line is out and another
# chunk had time to finish; fails if the run ended before that.
kill_after_stage1() {
    local out=$1
    shift
    "$@" >"$out" 2>/dev/null &
    local pid=$!
    for _ in $(seq 600); do
        [[ -s $out ]] && break
        sleep 0.05
    done
    sleep 0.2
    kill -9 "$pid" 2>/dev/null || fail "the run ended before it could be stopped"
    wait "$pid" 2>/dev/null || true
    [[ $(wc -l <"$out") -ge 1 ]] || fail "the stopped run printed no line"
}
phases_from() {  # STEP: the phases a run resumed at STEP prints (stage1 300, mid 50300, end 100300)
    local p=""
    (($1 <= 300)) && p+="stage1 "
    (($1 <= 50300)) && p+="stage2_mid "
    echo "${p}stage2_end "
}
ck="$dir/ck.cac"
args=(--seed 3 --stage1 300 --stage2 100000 --episodes 2 --options "$fast" --checkpoint "$ck"
      --checkpoint-every 1000)
kill_after_stage1 "$dir/ck1.csv" "$prog" "${args[@]}"
[[ -f $ck && -f $ck.run ]] || fail "no checkpoint or no $ck.run was written"
cp "$ck" "$dir/ck_stopped.cac"
# Another run's arguments are refused, and the file is left as it was.
if "$prog" "${args[@]}" --seed 4 >/dev/null 2>"$dir/other.err"; then
    fail "a run with another seed continued the checkpoint"
fi
grep -q "was not written by this run" "$dir/other.err" || fail "no message for another run's file"
cmp -s "$ck" "$dir/ck_stopped.cac" || fail "a refused run changed the checkpoint"
"$prog" "${args[@]}" >"$dir/ck2.csv" 2>"$dir/ck2.err"
at=$(sed -n 's/.*resuming from .* at \([0-9]*\) steps$/\1/p' "$dir/ck2.err")
[[ -n $at ]] || fail "the second run did not resume: $(cat "$dir/ck2.err")"
((at >= 300 && at < 100300)) || fail "resumed at $at steps, outside the run"
[[ $(phases_of "$dir/ck2.csv") == $(phases_from "$at") ]] ||
    fail "resumed at $at, the run printed $(phases_of "$dir/ck2.csv")"
if ((at == 300)); then
    [[ $(head -1 "$dir/ck1.csv" | figures) == $(head -1 "$dir/ck2.csv" | figures) ]] ||
        fail "stage 1's line changed on resume"
fi
grep -q "^3,300,stage2_end,100000," "$dir/ck2.csv" || fail "no stage2_end line"
# A finished file: nothing left to train, the last line again with the same figures.
"$prog" "${args[@]}" >"$dir/ck3.csv" 2>/dev/null
[[ $(figures "$dir/ck3.csv") == $(tail -1 "$dir/ck2.csv" | figures) ]] ||
    fail "a finished checkpoint trained again or printed another line"

# The grid with CHECKPOINT_EVERY continues a run stopped as above (the same command the
# script runs, its lines in the part file). The finished file has each phase once, stage 1's
# that of the stopped run, and nothing else is left.
mkdir -p "$dir/grid_ck"
gck="$dir/grid_ck/s3_300.ckpt.cac"
kill_after_stage1 "$dir/grid_ck/s3_300.csv.part" "$prog" --seed 3 --stage1 300 --stage2 100000 \
    --options "$fast" --checkpoint "$gck" --checkpoint-every 1000
cp "$dir/grid_ck/s3_300.csv.part" "$dir/grid_stopped.csv"
SEEDS=3 STAGE2=100000 OPTIONS="$fast" CHECKPOINT_EVERY=1000 bash "$script" "$build" \
    "$dir/grid_ck" >"$dir/grid_ck.out" 2>"$dir/grid_ck.err"
grep -q "resuming from $gck at" "$dir/grid_ck.err" || fail "the grid did not continue the stopped run"
f="$dir/grid_ck/s3_300.csv"
[[ $(phases_of "$f") == "stage1 stage2_mid stage2_end " ]] ||
    fail "the continued grid run has not its three phases once each: $(cat "$f")"
[[ $(head -1 "$f" | figures) == $(head -1 "$dir/grid_stopped.csv" | figures) ]] ||
    fail "stage 1's figures changed on resume"
[[ ! -e $f.part && ! -e $gck && ! -e $gck.run ]] ||
    fail "a finished run left its part file or checkpoint"
grep -q "^| 300 | 3 | " "$dir/grid_ck.out" || fail "no table row for the continued run"

# --eval-every: the curve's lines at every 1000 steps of stage 2 but the middle and the end,
# and the run's own lines the same as without it (evaluating trains nothing).
curve_args=(--seed 5 --stage1 700 --stage2 6000 --episodes 3 --options "$fast")
"$prog" "${curve_args[@]}" >"$dir/plain.csv"
"$prog" "${curve_args[@]}" --eval-every 1000 >"$dir/curve.csv"
[[ $(grep stage2_at "$dir/curve.csv" | cut -d, -f4 | tr '\n' ' ') == "1000 2000 4000 5000 " ]] ||
    fail "the curve's steps: $(grep stage2_at "$dir/curve.csv" | cut -d, -f4 | tr '\n' ' ')"
[[ $(grep -v stage2_at "$dir/curve.csv" | figures) == $(figures "$dir/plain.csv") ]] ||
    fail "--eval-every changed the run"
# Steps the progress callback never sees are refused, not left out of the curve.
set +e
"$prog" "${curve_args[@]}" --eval-every 1500 >/dev/null 2>"$dir/bad_every.err"
status=$?
set -e
[[ $status -eq 2 ]] || fail "--eval-every 1500 exited $status, not 2"
grep -q -- "--eval-every: N, half of --stage2" "$dir/bad_every.err" || fail "no message for --eval-every 1500"
