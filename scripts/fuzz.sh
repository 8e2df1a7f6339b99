#!/usr/bin/env bash
# Fuzzes the file loaders and the options parsers with libFuzzer (clang from Debian), under
# AddressSanitizer and UndefinedBehaviorSanitizer, in ${CAC_FUZZ_DIR:-build-fuzz}.
#
#   scripts/fuzz.sh [SECONDS]   each target runs SECONDS (default 30) from the seed corpus in
#                               tests/fuzz/corpus (new inputs go to the build folder, not there);
#                               prints executions, coverage and crashes; exits 1 on a crash,
#                               with the input in ${CAC_FUZZ_DIR}/artifacts-<target>/
#   scripts/fuzz.sh --seeds     rewrites the seed corpus from tests/fuzz/make_seeds.cpp
#
# scripts/test.sh runs it for 20 seconds a target; a longer run is the same command with a
# larger SECONDS (docs/robustness.md says what was run).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${CAC_FUZZ_DIR:-build-fuzz}
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
    -DCMAKE_CXX_COMPILER=clang++ -DCAC_BUILD_TESTS=OFF -DCAC_BUILD_BENCH=OFF \
    -DCAC_BUILD_EXAMPLES=OFF -DCAC_BUILD_FUZZ=ON -DCMAKE_C_FLAGS="$flags" \
    -DCMAKE_CXX_FLAGS="$flags" >/dev/null
cmake --build "$build" -j"$(nproc)" --target fuzz_load fuzz_options fuzz_make_seeds >/dev/null
if [[ "${1:-}" == "--seeds" ]]; then
    rm -rf tests/fuzz/corpus
    mkdir -p tests/fuzz/corpus/load tests/fuzz/corpus/options
    "$build"/tests/fuzz/fuzz_make_seeds tests/fuzz/corpus
    ls -l tests/fuzz/corpus/*
    exit 0
fi
seconds=${1:-30}
status=0
for target in load options; do
    work="$build/corpus-$target"
    artifacts="$build/artifacts-$target/"
    mkdir -p "$work" "$artifacts"
    log="$build/fuzz_$target.log"
    if ! ASAN_OPTIONS=detect_leaks=0 "$build/tests/fuzz/fuzz_$target" "$work" \
        "tests/fuzz/corpus/$target" -max_total_time="$seconds" -rss_limit_mb=2048 \
        -malloc_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$artifacts" >"$log" 2>&1; then
        status=1
    fi
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -1)
    crashes=$(find "$artifacts" -type f | wc -l)
    echo "fuzz_$target: ${runs:-?} executions in ${seconds} s, ${cov:-cov: ?} edges, $crashes crashes"
done
[[ $status -eq 0 ]] || echo "fuzzing found a crash: see $build/fuzz_*.log and $build/artifacts-*/"
exit $status
