#!/usr/bin/env bash
# Installs the Debian 12 packages cac needs to build and test, if any are missing.
# Usage: scripts/deps.sh [--bench]   (--bench adds PyTorch for the reference benchmarks)
set -euo pipefail
# libfcl-dev brings libccd-dev and liboctomap-dev; nlohmann-json3-dev is for the picture
# tool only (tools/draw_auv), librsvg2-bin turns its SVG into PNG.
# clang and libclang-rt-14-dev are for the libFuzzer targets (scripts/fuzz.sh); numpy,
# pytest, tqdm and venv for the Python package (python/cac) and its tests; matplotlib for the
# PNG pictures (tools/plot.py); distributed (Dask) for the Table II sweeps
# (experiments/sweep).
packages=(build-essential cmake pkg-config python3 libeigen3-dev libfcl-dev libccd-dev
          libgtest-dev libbenchmark-dev nlohmann-json3-dev librsvg2-bin clang libclang-rt-14-dev
          python3-numpy python3-pytest python3-tqdm python3-venv python3-setuptools python3-wheel
          python3-matplotlib python3-distributed)
if [[ "${1:-}" == "--bench" ]]; then
  packages+=(python3-torch python3-numpy libopenblas0-pthread)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}"
fi
