#!/usr/bin/env bash
# The README's second command: installs what is missing, builds, fuzzes for a minute, runs
# the multithreaded tests under ThreadSanitizer, then every test.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
# A short fuzzing run of the file loaders and option parsers first, so ctest's summary stays
# the last line.
scripts/fuzz.sh 20
# The tests where threads share an agent, under ThreadSanitizer.
scripts/sanitize.sh --thread
build=${CAC_BUILD_DIR:-build}
cd "$build"
ctest --output-on-failure -j"$(nproc)" --timeout 600
