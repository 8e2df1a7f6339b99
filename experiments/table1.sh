#!/usr/bin/env bash
# Table I of the paper on cart-pole: safe rate over 100 evaluation episodes after stage 1
# (10k, 30k, 50k steps), after 100k stage-2 steps and after 200k, plus the target rate.
# Runs the three rows at once (one process each) with examples/train_cartpole and its
# default options, then prints the table. "After stage 2" is the agent the job delivers: the
# stage-2 snapshot chosen on a validation environment (see train_cartpole.c); the last
# column is the policy at the end of stage 2.
#
# usage: experiments/table1.sh [BUILD_DIR] [SEED]      (about 8 minutes on 2 cores)
#
#   BUILD_DIR  default build;  SEED the training seed, default 1.
set -euo pipefail
if [[ ${1:-} == -h || ${1:-} == --help ]]; then
    sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"
    exit 0
fi
repo="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$repo/build}"
seed="${2:-1}"
out="$(mktemp -d)"
for s1 in 10000 30000 50000; do
    "$build/examples/train_cartpole" --seed "$seed" --stage1 "$s1" --stage2 200000 --mid-eval \
        --quiet --out "$out/agent_$s1.cac" > "$out/row_$s1.log" &
done
wait
echo "| stage-1 steps | after stage 1 | after 100k of stage 2 | after stage 2 | at the target (100k / end) | last policy: safe, at the target |"
echo "|---|---|---|---|---|---|"
for s1 in 10000 30000 50000; do
    # "LABEL: safe rate X%, target rate Y%, ..." -> X or Y
    safe() { grep "^$1" "$out/row_$s1.log" | sed -E 's/.*safe rate ([0-9.]+)%.*/\1%/'; }
    target() { grep "^$1" "$out/row_$s1.log" | sed -E 's/.*target rate ([0-9.]+)%.*/\1%/'; }
    sel='after stage 2 (selected snapshot)'
    last='after stage 2 (last policy)'
    echo "| ${s1} | $(safe 'after stage 1') | $(safe 'after 100000') | $(safe "$sel") | $(target 'after 100000') / $(target "$sel") | $(safe "$last"), $(target "$last") |"
done
echo
echo "seed $seed; logs in $out"
