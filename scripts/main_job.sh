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
# How well V1(s0) predicts what happens from s0 (2000 episodes over the whole track, 1 s).
"$build"/examples/certificate_check cartpole_agent.cac | sed -n '2,5p;$p'
# The monitor exits with 3 when the cart left the safe set under it: that is a finding about
# the certificate to report, not a failure of the job.
status=0
"$build"/examples/safety_monitor cartpole_agent.cac --steps 200 > safety_monitor.log || status=$?
tail -n 6 safety_monitor.log
case $status in
    0) ;;
    3) echo "safety_monitor: the cart left the safe set under the monitor (see safety_monitor.log)" ;;
    *) exit "$status" ;;
esac
