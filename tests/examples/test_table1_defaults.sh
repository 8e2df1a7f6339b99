#!/usr/bin/env bash
# The Table I grid runner end to end at a tiny budget: two seeds of one row, the table, and a
# second call that finds every run done and trains nothing.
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
