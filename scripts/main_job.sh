#!/usr/bin/env bash
# The README's first command: installs what is missing, builds, trains a cart-pole with CAC
# (stage 1 then stage 2), certifies and calibrates its safety critic, exports the certificate
# file, checks it on held-out Monte Carlo states, draws the training curves and the
# certificate against Monte Carlo over initial states (when matplotlib is there), and runs
# the shield in front of four poor nominal controllers, as delivered and with the plain rule.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
build=${CAC_BUILD_DIR:-build}
"$build"/examples/train_cartpole --out cartpole_agent.cac --metrics cartpole_metrics.csv "$@"
"$build"/examples/certify_cartpole cartpole_agent.cac --certificate cartpole_certificate.cac \
    --grid-json cartpole_grid.json | grep -v -e '^  certify:' -e '^  grid:'
# The pictures (docs/pictures.md) need matplotlib, which scripts/deps.sh installs for Debian's
# python3; another python3 first on PATH (e.g. pyenv's) may lack it, so the first of the two
# that imports it draws. Without one the job goes on without pictures.
plot_python=""
for py in python3 /usr/bin/python3; do
    if command -v "$py" >/dev/null && "$py" -c "import matplotlib" 2>/dev/null; then
        plot_python=$py
        break
    fi
done
if [[ -n $plot_python ]]; then
    "$plot_python" tools/plot.py curves cartpole_metrics.csv --label "cart-pole, CAC" \
        --title "Cart-pole training: stage 1 (safety) then stage 2 (drive to x = 2)" \
        -o cartpole_training.png
    "$plot_python" tools/plot.py grid cartpole_grid.json -o cartpole_grid.png
else
    echo "pictures skipped: no python3 here imports matplotlib (apt-get install python3-matplotlib)"
fi
# shield_cartpole exits with 3 when a controller left the track in more than 1% of its
# shielded episodes: a finding about the certificate to report, not a failure of the job.
# First the shield as the certificate file carries it (certify_cartpole's --shield-options),
# then the library's default rule on the same file, side by side (docs/safety-runtime.md).
shield_run() {  # LABEL [shield_cartpole options...]
    local label=$1 status=0
    shift
    echo "shield, $label:"
    "$build"/examples/shield_cartpole cartpole_certificate.cac "$@" || status=$?
    case $status in
        0) ;;
        3) echo "shield_cartpole: more than 1% of shielded episodes left the track ($label)" ;;
        *) exit "$status" ;;
    esac
}
shield_run "the setting the certificate carries"
shield_run "the library's default rule (shield_gate=action;shield_margin=0)" \
    --options "shield_gate=action;shield_margin=0"
