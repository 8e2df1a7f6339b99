#!/usr/bin/env bash
# The README's first command: installs what is missing, builds, trains a cart-pole with CAC
# (stage 1 then stage 2), certifies and calibrates its safety critic, exports the certificate
# file, checks it on held-out Monte Carlo states, and runs the shield in front of four poor
# nominal controllers.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
build=${CAC_BUILD_DIR:-build}
"$build"/examples/train_cartpole --out cartpole_agent.cac "$@"
"$build"/examples/certify_cartpole cartpole_agent.cac --certificate cartpole_certificate.cac |
    grep -v '^  certify:'
# shield_cartpole exits with 3 when a controller left the track in more than 1% of its
# shielded episodes: a finding about the certificate to report, not a failure of the job.
status=0
"$build"/examples/shield_cartpole cartpole_certificate.cac || status=$?
case $status in
    0) ;;
    3) echo "shield_cartpole: more than 1% of shielded episodes left the track" ;;
    *) exit "$status" ;;
esac
