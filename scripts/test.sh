#!/usr/bin/env bash
# The README's second command: installs what is missing, builds with warnings as errors,
# fuzzes for a minute, runs the multithreaded tests under ThreadSanitizer and the fast tests
# under AddressSanitizer and UndefinedBehaviorSanitizer, then every test (the clang-format
# check among them: the ctest test `format`).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
CAC_WERROR=1 scripts/build.sh
# A short fuzzing run of the file loaders and option parsers first, so ctest's summary stays
# the last line.
scripts/fuzz.sh 20
# The tests where threads share an agent, under ThreadSanitizer; then every test but the slow
# ones under ASan and UBSan (the slow ones add more time instrumented than they find).
scripts/sanitize.sh --thread
scripts/sanitize.sh --fast
build=${CAC_BUILD_DIR:-build}
cd "$build"
ctest --output-on-failure -j"$(nproc)" --timeout 600
