#!/usr/bin/env bash
# The README's second command: installs what is missing, builds, runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
build=${CAC_BUILD_DIR:-build}
cd "$build"
ctest --output-on-failure -j"$(nproc)" --timeout 600
