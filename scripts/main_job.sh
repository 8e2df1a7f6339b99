#!/usr/bin/env bash
# The README's first command: installs what is missing, builds, trains a certified
# cart-pole (stage 1 then stage 2), prints its certificate and safe rate, and shows the
# run-time safety monitor on the saved agent.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
build=${CAC_BUILD_DIR:-build}
"$build"/examples/train_cartpole --out cartpole_agent.cac "$@"
"$build"/examples/safety_monitor cartpole_agent.cac --steps 200 | tail -n 6
