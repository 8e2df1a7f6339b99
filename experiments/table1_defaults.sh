#!/usr/bin/env bash
# Table I with the library's defaults: experiments/table1_defaults (NULL options, the last
# policy) for every stage-1 budget and training seed, JOBS processes at a time, then a table
# of the safe and target rates per seed and their mean. Each run writes OUT/s<SEED>_<ROW>.csv;
# a run whose file already ends with its stage2_end line is skipped, so a grid cut short
# resumes where it stopped when started again with the same OUT.
#
# usage: experiments/table1_defaults.sh [BUILD_DIR] [OUT]
#
#   BUILD_DIR  default build;  OUT the results folder, default table1_defaults_results.
#   SEEDS="1 2 3 4", ROWS="10k 30k 50k", STAGE2=200k, JOBS=2, OPTIONS (agent options,
#   default none) and EVAL_EVERY (table1_defaults --eval-every, default 0) come from the
#   environment. Run times: docs/experiments/README.md ("Table I with the library's
#   defaults").
#   CHECKPOINT_EVERY=C (default unset) saves each run's agent to OUT/s<SEED>_<ROW>.ckpt.cac
#   every C environment steps, and a run stopped part way continues from there (with the
#   same SEEDS, STAGE2 and OPTIONS: table1_defaults refuses another run's checkpoint). Each
#   chunk is a training call of its own that starts a fresh episode, so these runs' figures
#   are not those of the runs without checkpoints (docs/experiments/README.md's grids).
set -euo pipefail
if [[ ${1:-} == -h || ${1:-} == --help ]]; then
    sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"
    exit 0
fi
repo="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$repo/build}"
out="${2:-table1_defaults_results}"
seeds="${SEEDS:-1 2 3 4}"
rows="${ROWS:-10k 30k 50k}"
mkdir -p "$out"

run_one() {  # SEED ROW: one training into OUT/sSEED_ROW.csv, atomically
    local file="$out/s$1_$2.csv"
    if [[ -f $file ]] && grep -q ',stage2_end,' "$file"; then return 0; fi
    local args=(--seed "$1" --stage1 "$2" --stage2 "${STAGE2:-200k}")
    if [[ -n ${OPTIONS:-} ]]; then args+=(--options "$OPTIONS"); fi
    if [[ -n ${EVAL_EVERY:-} ]]; then args+=(--eval-every "$EVAL_EVERY"); fi
    local ckpt="$out/s$1_$2.ckpt.cac"
    if [[ -z ${CHECKPOINT_EVERY:-} ]]; then
        # A checkpoint left from a run with CHECKPOINT_EVERY is not this run's.
        rm -f "$ckpt" "$ckpt.run"
        "$build/experiments/table1_defaults" "${args[@]}" > "$file.part" && mv "$file.part" "$file"
        return
    fi
    # A resumed run prints the lines still to come (and may repeat the last one): append,
    # then keep the last line of each phase and stage-2 step.
    [[ -f $ckpt ]] || : > "$file.part"
    "$build/experiments/table1_defaults" "${args[@]}" --checkpoint "$ckpt" \
        --checkpoint-every "$CHECKPOINT_EVERY" >> "$file.part" || return
    tac "$file.part" | awk -F, '!seen[$3 "," $4]++' | tac > "$file.tmp" && mv "$file.tmp" "$file" &&
        rm -f "$file.part" "$ckpt" "$ckpt.run"
}
export -f run_one
export build out CHECKPOINT_EVERY EVAL_EVERY
for r in $rows; do for s in $seeds; do echo "$s $r"; done; done |
    xargs -P "${JOBS:-2}" -n 2 bash -c 'run_one "$0" "$1"'

# seed,stage1_steps,phase,stage2_steps,safe_rate,goal_rate,... -> one table row per seed
echo "| stage-1 steps | seed | after stage 1: safe | middle of stage 2: safe, target | end of stage 2: safe, target |"
echo "|---|---|---|---|---|"
for r in $rows; do
    cat $(for s in $seeds; do echo "$out/s${s}_$r.csv"; done) 2>/dev/null | awk -F, -v row="$r" -v seeds="$seeds" '
        { safe[$1 "," $3] = $5 * 100; goal[$1 "," $3] = $6 * 100; seen[$1] = 1 }
        END {
            n = 0
            split(seeds, order, " ")
            for (i = 1; i in order; i++) {
                s = order[i]
                if (!(s in seen)) continue
                printf "| %s | %s | %.0f%% | %.0f%%, %.0f%% | %.0f%%, %.0f%% |\n", row, s,
                    safe[s ",stage1"], safe[s ",stage2_mid"], goal[s ",stage2_mid"],
                    safe[s ",stage2_end"], goal[s ",stage2_end"]
                n++; a += safe[s ",stage1"]; b += safe[s ",stage2_mid"]
                c += goal[s ",stage2_mid"]; d += safe[s ",stage2_end"]; e += goal[s ",stage2_end"]
            }
            if (n) printf "| %s | mean of %d | %.1f%% | %.1f%%, %.1f%% | %.1f%%, %.1f%% |\n",
                row, n, a / n, b / n, c / n, d / n, e / n
        }'
done
