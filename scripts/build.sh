#!/usr/bin/env bash
# Configures and builds cac (Release) into ${CAC_BUILD_DIR:-build}. Warnings are errors on
# every target when CI runs it (CI=true) or CAC_WERROR=1 asks (scripts/test.sh does); the main
# job builds without, since a user's compiler may warn where the one CI uses does not.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${CAC_BUILD_DIR:-build}
werror=OFF
if [[ "${CI:-}" == true || "${CAC_WERROR:-0}" == 1 ]]; then
    werror=ON
fi
# Passed either way: the cache would otherwise keep the last run's value.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_COMPILE_WARNING_AS_ERROR=$werror \
    >/dev/null
cmake --build "$build" -j"$(nproc)"
