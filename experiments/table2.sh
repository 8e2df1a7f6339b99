#!/usr/bin/env bash
# Table II on auv_pool: the five variants of the paper's comparison (docs/method.md), in two
# rounds on a 2-core machine, then the table (DIR/table2.md and DIR/table2.csv). A rerun
# resumes: finished variants are skipped and unfinished ones continue from their last
# checkpoint.
#
# usage: experiments/table2.sh [BUILD_DIR] [DIR] [STEPS] [SEED]
#
#   BUILD_DIR  default build;  DIR default table2-results;  STEPS environment steps per stage,
#   default 100000 (the runner takes a gradient step after every 4th: table2 --steps-per-update);
#   SEED training seed, default 1 (evaluation: 100 episodes on layouts of seed 1001).
# Extra agent options: TABLE2_OPTIONS="key=value;...". Logs: DIR/<variant>.log.
#
# Order: stage 1 beside T-O(0.5); then CAC, the unrestricted stage 2 (both continue stage
# 1's agent) and T-O(0.25) together, three processes on two cores, which keeps both cores
# busy to the end (a second thread speeds a step up only 1.6x).
set -euo pipefail
if [[ ${1:-} == -h || ${1:-} == --help ]]; then
    sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"
    exit 0
fi
build=${1:-build}
dir=${2:-table2-results}
steps=${3:-100000}
seed=${4:-1}
bin="$build/experiments/table2"
[[ -x "$bin" ]] || { echo "table2.sh: $bin is not built" >&2; exit 1; }
mkdir -p "$dir"
run() {  # variant threads
    "$bin" --dir "$dir" --variant "$1" --steps "$steps" --seed "$seed" --threads "$2" \
        --options "${TABLE2_OPTIONS:-}" >>"$dir/$1.log" 2>&1
}
started=$(date +%s)
run stage1 1 & a=$!
run to0.5 1 & b=$!
wait $a
wait $b
run cac 1 & a=$!
run unrestricted 1 & b=$!
run to0.25 1 & c=$!
wait $a
wait $b
wait $c
"$bin" --dir "$dir" --report
echo "table2.sh: $(( $(date +%s) - started )) s in all; budget $steps steps per stage, seed $seed"
