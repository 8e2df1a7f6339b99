#!/usr/bin/env bash
# Configures and builds cac (Release) into ${CAC_BUILD_DIR:-build}.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${CAC_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)"
