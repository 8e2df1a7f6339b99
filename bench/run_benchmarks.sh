#!/usr/bin/env bash
# One command for the performance comparison against PyTorch (docs/performance.md): builds the
# benchmark programs if needed, runs them (with OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE unset, and
# once more with the machine's own environment), runs the PyTorch reference scripts of
# bench/reference on the same shapes in the same run, and prints a Markdown table with ratios.
#
#   bench/run_benchmarks.sh [BUILD_DIR] [RESULTS_DIR]
#
#   BUILD_DIR    default <repo>/build (configured as Release if it has no CMakeCache.txt)
#   RESULTS_DIR  default <repo>/bench/results-<date>; raw outputs and summary.md go there
#                (bench/.gitignore keeps results-*/ out of git)
#
# Environment: TORCH_SECONDS (default 5) per PyTorch update run; CAC_REPS (default 3)
# repetitions per cac benchmark (the table quotes their median); CAC_MIN_TIME (default 0.3 s
# per repetition); CAC_FILTER (default all) a --benchmark_filter regex; PYTHON (default
# /usr/bin/python3, where Debian's python3-torch installs). Without torch the cac figures are
# still measured and the PyTorch column and the ratios are left empty, with a message saying
# why. The whole run takes about 3 minutes on 2 cores.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${1:-$REPO/build}"
RESULTS="${2:-$REPO/bench/results-$(date +%Y%m%d-%H%M%S)}"
TORCH_DIR="$REPO/bench/reference"
TORCH_SECONDS="${TORCH_SECONDS:-5}"
REPS="${CAC_REPS:-3}"
MIN_TIME="${CAC_MIN_TIME:-0.3}"
FILTER="${CAC_FILTER:-.}"
PYTHON="${PYTHON:-/usr/bin/python3}"
# The clean setting: OpenBLAS picks its kernels from the CPU. These machines export
# OPENBLAS_CORETYPE=Haswell, which roughly halves sgemm speed on them.
CLEAN=(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE)

mkdir -p "$RESULTS"
RESULTS="$(cd "$RESULTS" && pwd)"
echo "== results: $RESULTS"

# ---- (a) build -----------------------------------------------------------------------
if [[ ! -f "$BUILD/CMakeCache.txt" ]]; then
    echo "== configuring $BUILD (Release)"
    cmake -S "$REPO" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >"$RESULTS/cmake-configure.log"
fi
echo "== building cac_bench in $BUILD"
cmake --build "$BUILD" --target cac_bench cac_bench_auv cac_bench_gemm -j"$(nproc)" >"$RESULTS/cmake-build.log" 2>&1 || {
    tail -30 "$RESULTS/cmake-build.log"
    exit 1
}
BUILD_TYPE="$(sed -n 's/^CMAKE_BUILD_TYPE:[A-Z]*=//p' "$BUILD/CMakeCache.txt")"
[[ "$BUILD_TYPE" == "Release" ]] || echo "!! warning: $BUILD has CMAKE_BUILD_TYPE='$BUILD_TYPE', not Release"
BENCH="$BUILD/bench/cac_bench"

# ---- machine ---------------------------------------------------------------------------
{
    echo "date: $(date -Iseconds)"
    echo "cpu: $(lscpu | sed -n 's/^Model name:[[:space:]]*//p' | head -1)"
    echo "nproc: $(nproc)"
    echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
    echo "machine OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE-(unset)} OPENBLAS_L2_SIZE=${OPENBLAS_L2_SIZE-(unset)}"
    echo "cac build: $BUILD ($BUILD_TYPE)"
    for setting in clean machine; do
        if [[ $setting == clean ]]; then run=("${CLEAN[@]}"); else run=(env); fi
        core=$("${run[@]}" "$PYTHON" - <<'EOF' 2>/dev/null || echo "?"
import ctypes
lib = ctypes.CDLL("/usr/lib/x86_64-linux-gnu/openblas-serial/libopenblas.so.0")
lib.openblas_get_corename.restype = ctypes.c_char_p
print(lib.openblas_get_corename().decode())
EOF
)
        echo "serial OpenBLAS kernel with $setting env: $core"
    done
    blas=$(ldd "$BUILD"/libcac.so.* 2>/dev/null | awk '/blas/ {print $1 " => " $3}' | sort -u | tr '\n' ' ')
    echo "libcac links: ${blas:-no BLAS (its own GEMM); OPENBLAS_* settings do not affect cac}"
    echo "torch: $("$PYTHON" -c 'import torch; print(torch.__version__)' 2>&1 | tail -1)"
} | tee "$RESULTS/machine.txt"
lscpu >"$RESULTS/lscpu.txt"

# ---- (b) cac ---------------------------------------------------------------------------
run_cac() {  # label, env command...
    local label=$1
    shift
    echo "== cac_bench ($label env)"
    "$@" "$BENCH" --benchmark_filter="$FILTER" --benchmark_repetitions="$REPS" \
        --benchmark_min_time="$MIN_TIME" --benchmark_out="$RESULTS/cac_$label.json" \
        --benchmark_out_format=json --benchmark_report_aggregates_only=true \
        2>&1 | tee "$RESULTS/cac_$label.txt"
}
run_cac clean "${CLEAN[@]}"
run_cac machine env

# ---- (c) PyTorch -----------------------------------------------------------------------
# The fastest PyTorch setting found on the 2-core machines: OpenBLAS single-threaded (torch's
# own intra-op threads do the parallel work) and passive OpenMP waiting. With the default
# (active, spinning) policy the 2-thread run collapses whenever anything else uses a core: the
# spinning thread takes the core its partner needs.
TORCH_ENV=(OPENBLAS_NUM_THREADS=1 OMP_WAIT_POLICY=passive)
# torch_cac_update.py: stage obs H threads seconds; actor 2 x H, critics 3 x H, batch 256.
# torch_query_latency.py: obs H layers; one critic, batch 1 and 64, one thread.
: >"$RESULTS/torch.txt"
if "$PYTHON" -c 'import torch' 2>/dev/null; then
    for args in "2 17 256 1" "2 17 256 2" "1 17 256 1" "1 4 64 1" "2 4 64 1"; do
        echo "== torch_cac_update.py $args $TORCH_SECONDS (clean env, ${TORCH_ENV[*]})"
        # shellcheck disable=SC2086
        "${CLEAN[@]}" "${TORCH_ENV[@]}" "$PYTHON" "$TORCH_DIR/torch_cac_update.py" $args \
            "$TORCH_SECONDS" 2>&1 | tee -a "$RESULTS/torch.txt"
    done
    for args in "17 256 3" "4 64 2"; do
        echo "== torch_query_latency.py $args (clean env, ${TORCH_ENV[*]})"
        # shellcheck disable=SC2086
        "${CLEAN[@]}" "${TORCH_ENV[@]}" "$PYTHON" "$TORCH_DIR/torch_query_latency.py" $args \
            2>&1 | tee -a "$RESULTS/torch.txt"
    done
else
    # torch.txt then holds only this line; the table below repeats it above its rows, so the
    # empty PyTorch and ratio columns explain themselves.
    echo "!! PyTorch reference skipped: $PYTHON cannot import torch (Debian 12:" \
        "scripts/deps.sh --bench, or apt-get install python3-torch libopenblas0-pthread)" |
        tee -a "$RESULTS/torch.txt"
fi
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$RESULTS/machine.txt"

# ---- table -----------------------------------------------------------------------------
"$PYTHON" - "$RESULTS" <<'EOF' | tee "$RESULTS/summary.md"
import json, re, sys, pathlib

res = pathlib.Path(sys.argv[1])
to_us = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}

def load(label):
    """name -> median real time in us, from a cac_bench json (aggregates only)."""
    p = res / f"cac_{label}.json"
    if not p.exists():
        return {}
    data = json.loads(p.read_text())
    out, single = {}, {}
    for b in data["benchmarks"]:
        name = b.get("run_name", b["name"]).replace("/real_time", "")
        t = b["real_time"] * to_us[b["time_unit"]]
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") == "median":
                out[name] = t
        else:
            single[name] = t
    for k, v in single.items():
        out.setdefault(k, v)
    return out

cac, cac_env = load("clean"), load("machine")

torch_step, torch_q = {}, {}
tt = (res / "torch.txt").read_text() if (res / "torch.txt").exists() else ""
for m in re.finditer(r"stage=(\d) obs=(\d+) H=(\d+) threads=(\d+): .*\(([\d.]+) ms/step\)", tt):
    torch_step[tuple(int(x) for x in m.groups()[:4])] = float(m.group(5)) * 1e3
for m in re.finditer(r"Q\(obs=(\d+),H=(\d+)x(\d+)\) batch=(\d+): ([\d.]+) us/call, ([\d.]+) us/query", tt):
    obs, H, L, B = (int(x) for x in m.groups()[:4])
    torch_q[(obs, H, B)] = float(m.group(6))

def fmt(us, unit):
    if us is None:
        return "—"
    return f"{us / 1e3:.2f} ms" if (unit == "ms" or us >= 1000) else f"{us:.3g} us"

# measurement, cac benchmark, divisor (per-query rows), unit, torch value (us), target (us),
# shape note
rows = [
    ("AUV stage-2 step, 1 thread", "BM_GradientStep/auv/2/1", 1, "ms", torch_step.get((2, 17, 256, 1)), 11000,
     "same shape both sides"),
    ("AUV stage-2 step, 2 threads", "BM_GradientStep/auv/2/2", 1, "ms", torch_step.get((2, 17, 256, 2)), None,
     "same shape; target: faster than 1 thread"),
    ("AUV stage-1 step, 1 thread", "BM_GradientStep/auv/1/1", 1, "ms", torch_step.get((1, 17, 256, 1)), None,
     "same shape both sides"),
    ("AUV stage-2 step, 1 thread, query_precision=float", "BM_GradientStep/auv_float/2/1", 1, "ms", None, None,
     "without the half copy that the default (auto) refreshes at every safety-critic update"),
    ("cart-pole stage-1 step (example defaults: c2x64 a2x64 b256)", "BM_GradientStep/cartpole_b256/1/1", 1, "us",
     torch_step.get((1, 4, 64, 1)), 500, "PyTorch critics 3x64, cac 2x64"),
    ("cart-pole stage-2 step (example defaults: c2x64 a2x64 b256)", "BM_GradientStep/cartpole_b256/2/1", 1, "us",
     torch_step.get((2, 4, 64, 1)), 500, "PyTorch critics 3x64, cac 2x64"),
    ("cart-pole stage-2 step, 2 threads (example defaults, b256)", "BM_GradientStep/cartpole_b256/2/2", 1, "us", None, None, ""),
    ("cart-pole stage-1 step, c2x64 b128", "BM_GradientStep/cartpole/1/1", 1, "us",
     torch_step.get((1, 4, 64, 1)), None, "PyTorch: c3x64 a2x64 b256 (not the same shape)"),
    ("cart-pole stage-2 step, c2x64 b128", "BM_GradientStep/cartpole/2/1", 1, "us",
     torch_step.get((2, 4, 64, 1)), None, "PyTorch: c3x64 a2x64 b256 (not the same shape)"),
    ("cart-pole stage-2 step, 2 threads (b128)", "BM_GradientStep/cartpole/2/2", 1, "us", None, None, ""),
    ("cart-pole stage-1 step, c3x64 b256 (= PyTorch shape)", "BM_GradientStep/cartpole_c3x64_b256/1/1", 1, "us",
     torch_step.get((1, 4, 64, 1)), None, "same shape both sides"),
    ("cart-pole stage-2 step, c3x64 b256 (= PyTorch shape)", "BM_GradientStep/cartpole_c3x64_b256/2/1", 1, "us",
     torch_step.get((2, 4, 64, 1)), None, "same shape both sides"),
    ("query batch 1, Q(s,a), critic 3x256 obs 17 (default: auto = half)", "BM_QuerySafety/c3x256_obs17/Q", 1, "us",
     torch_q.get((17, 256, 1)), 6, "cac: min of 2 twin critics, inner weights half; PyTorch: 1 critic, float"),
    ("query batch 1, V(s), actor 2x256 + critic 3x256", "BM_QuerySafety/c3x256_obs17/V", 1, "us", None, None,
     "actor (float) + 2 critics"),
    ("query batch 64, per query, Q, 3x256", "BM_QuerySafetyBatch/c3x256_obs17/Q/64", 64, "us",
     torch_q.get((17, 256, 64)), None, "cac: 2 critics; PyTorch: 1 critic"),
    ("query batch 64, per query, V, 3x256", "BM_QuerySafetyBatch/c3x256_obs17/V/64", 64, "us", None, None, ""),
    ("query batch 1, Q(s,a), 3x256, query_precision=float", "BM_QuerySafety/c3x256_obs17_float/Q", 1, "us",
     torch_q.get((17, 256, 1)), None, "cac: 2 critics, float; PyTorch: 1 critic"),
    ("query batch 1, V(s), 3x256, query_precision=float", "BM_QuerySafety/c3x256_obs17_float/V", 1, "us", None, None,
     "actor + 2 critics"),
    ("query batch 64, per query, Q, 3x256, float", "BM_QuerySafetyBatch/c3x256_obs17_float/Q/64", 64, "us",
     torch_q.get((17, 256, 64)), None, "cac: 2 critics; PyTorch: 1 critic"),
    ("query batch 1, Q(s,a), critic 2x256 (default: auto = float)", "BM_QuerySafety/c2x256_obs17/Q", 1, "us", None, None,
     "the largest twin that auto keeps in float"),
    ("query batch 1, Q(s,a), 2x256, query_precision=half", "BM_QuerySafety/c2x256_obs17_half/Q", 1, "us", None, None,
     "what half would give there"),
    ("query batch 1, Q(s,a), critic 2x64 obs 4", "BM_QuerySafety/c2x64_obs4/Q", 1, "us",
     torch_q.get((4, 64, 1)), 0.5, "cac: min of 2 twin critics + checks; PyTorch: 1 critic"),
    ("query batch 1, V(s), actor 2x64 + critic 2x64", "BM_QuerySafety/c2x64_obs4/V", 1, "us", None, None,
     "actor + 2 critics"),
    ("query batch 64, per query, Q, 2x64", "BM_QuerySafetyBatch/c2x64_obs4/Q/64", 64, "us",
     torch_q.get((4, 64, 64)), None, "cac: 2 critics; PyTorch: 1 critic"),
    ("query batch 64, per query, V, 2x64", "BM_QuerySafetyBatch/c2x64_obs4/V/64", 64, "us", None, None, ""),
]

machine = (res / "machine.txt").read_text()
menv = re.search(r"machine (OPENBLAS_CORETYPE=\S+ OPENBLAS_L2_SIZE=\S+)", machine)
print("## cac vs PyTorch\n")
for line in machine.splitlines():
    print(f"- {line}")
print(f"- cac: median of the repetitions of each Google Benchmark run (real time); "
      "PyTorch: mean over its run. Ratio = PyTorch time / cac time (> 1: cac is faster).")
print("- 'cac' and 'PyTorch' columns: OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset "
      "(PyTorch also OPENBLAS_NUM_THREADS=1 OMP_WAIT_POLICY=passive, torch.set_num_threads(threads)); "
      "'cac, machine env': the machine's own environment "
      f"({menv.group(1) if menv else '?'}).\n")
for line in tt.splitlines():
    if line.startswith("!! PyTorch reference skipped"):
        print(line[3:] + ": no PyTorch figures or ratios in this run.\n")
print("| measurement | cac | PyTorch | ratio | target | cac, machine env | notes |")
print("|---|---|---|---|---|---|---|")
for label, name, div, unit, torch_us, target, note in rows:
    c = cac.get(name)
    if c is None and cac_env.get(name) is None:
        continue
    c = None if c is None else c / div
    ce = cac_env.get(name)
    ce = None if ce is None else ce / div
    ratio = f"{torch_us / c:.2f}x" if (torch_us and c) else "—"
    if target is not None and c is not None:
        tgt = f"<= {fmt(target, unit)}: {'met' if c <= target else 'NOT met'}"
    elif name == "BM_GradientStep/auv/2/2" and c and cac.get("BM_GradientStep/auv/2/1"):
        s = cac["BM_GradientStep/auv/2/1"] / c
        tgt = f"speed-up {s:.2f}x: {'met' if s > 1.05 else 'NOT met'}"
    else:
        tgt = ""
    print(f"| {label} | {fmt(c, unit)} | {fmt(torch_us, unit)} | {ratio} | {tgt} | {fmt(ce, unit)} | {note} |")
EOF

# ---- the AUV pool's geometry: FCL scan beside a plain analytic scan in the same run ----
echo "== cac_bench_auv"
"$BUILD/bench/cac_bench_auv" --benchmark_repetitions="$REPS" --benchmark_min_time="$MIN_TIME" \
    --benchmark_out="$RESULTS/cac_auv.json" --benchmark_out_format=json \
    --benchmark_report_aggregates_only=true 2>&1 | tee "$RESULTS/cac_auv.txt"
"$PYTHON" - "$RESULTS" <<'EOF' | tee -a "$RESULTS/summary.md"
import json, sys, pathlib
res = pathlib.Path(sys.argv[1])
to_us = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}
med, cpu = {}, {}
for b in json.loads((res / "cac_auv.json").read_text())["benchmarks"]:
    if b.get("aggregate_name", "median") == "median":
        med[b.get("run_name", b["name"])] = b["real_time"] * to_us[b["time_unit"]]
        cpu[b.get("run_name", b["name"])] = b["cpu_time"] * to_us[b["time_unit"]]
rows = [("one 9-beam scan, 9 cubes + 4 walls, FCL broadphase + exact", "BM_AuvScanFcl", 5.0),
        ("same scan, plain analytic loop over every box (reference)", "BM_AuvScanAnalytic", None),
        ("one environment step (PD, FCL contact, scan, observation)", "BM_AuvStep", 10.0),
        ("one step through cac_env_step (checks, rewards)", "BM_AuvStepCApi", 10.0),
        ("one reset (layout by rejection sampling, FCL distances)", "BM_AuvReset", None)]
print("\n## auv_pool geometry\n")
# CPU time beside real time: on a loaded machine only the CPU time means anything.
print("| measurement | real time | CPU time | target (real time) |")
print("|---|---|---|---|")
for label, name, target in rows:
    t = med.get(name)
    if t is None:
        continue
    tgt = f"<= {target:g} us: {'met' if t <= target else 'NOT met'}" if target else ""
    print(f"| {label} | {t:.2f} us | {cpu[name]:.2f} us | {tgt} |")
a, f = med.get("BM_AuvScanAnalytic"), med.get("BM_AuvScanFcl")
if a and f:
    print(f"\nFCL scan / analytic scan: {f / a:.2f}x the time")
EOF
# ---- the matrix products: GemmContext beside Eigen's kernel and the FMA peak, same run ----
echo "== cac_bench_gemm (clean env: OpenBLAS picks its kernels from the CPU)"
"${CLEAN[@]}" "$BUILD/bench/cac_bench_gemm" --benchmark_repetitions="$REPS" --benchmark_min_time="$MIN_TIME" \
    --benchmark_out="$RESULTS/cac_gemm.json" --benchmark_out_format=json \
    --benchmark_report_aggregates_only=true 2>&1 | tee "$RESULTS/cac_gemm.txt"
"$PYTHON" - "$RESULTS" <<'EOF' | tee -a "$RESULTS/summary.md"
import json, sys, pathlib
res = pathlib.Path(sys.argv[1])
rate = {}
chain = {}  # batch-1 matrix-vector chains: (microseconds per pass, GB/s)
for b in json.loads((res / "cac_gemm.json").read_text())["benchmarks"]:
    if b.get("aggregate_name", "median") != "median":
        continue
    name = b.get("run_name", b["name"])
    if "FLOP/s" in b:
        rate[name] = b["FLOP/s"] / 1e9
    elif "bytes/s" in b:
        chain[name] = (b["real_time"], b["bytes/s"] / 1e9)
print("\n## matrix products (GFLOP/s of CPU time, median)\n")
peak = rate.get("BM_FmaPeak")
if peak:
    print(f"FMA peak of one core (16 independent chains): {peak:.0f} GFLOP/s\n")
print("| product (M x N x K) | GemmContext | Eigen's kernel | OpenBLAS, 1 thread | vs Eigen | vs OpenBLAS |")
print("|---|---|---|---|---|---|")
cell = lambda x: f"{x:.0f}" if x else "—"
for name, g in rate.items():
    if not name.startswith("BM_GemmContext/"):
        continue
    shape = name.split("/", 1)[1]
    e, o = rate.get("BM_EigenProduct/" + shape), rate.get("BM_OpenBlas/" + shape)
    vs = lambda x: f"{g / x:.2f}x" if x else "—"
    print(f"| {shape} | {g:.0f} | {cell(e)} | {cell(o)} | {vs(e)} | {vs(o)} |")
print("\n## batch-1 chains of 256 x 256 matrix-vector products (the floor of a query)\n")
print("One matrix (256 KB), one critic's two hidden layers, the twin's four (1 MB), each")
print("product on its own matrix: microseconds per pass (GB/s of weights read), median.\n")
print("| products | gemv_n, float | half weights | OpenBLAS sgemv, float |")
print("|---|---|---|---|")
for count in (1, 2, 4):
    row = []
    for kind in ("BM_GemvChain", "BM_GemvChainHalf", "BM_GemvChainOpenBlas"):
        t = chain.get(f"{kind}/256x256x{count}")
        row.append(f"{t[0]:.2f} ({t[1]:.0f})" if t else "—")
    print(f"| {count} | " + " | ".join(row) + " |")
EOF
echo "== summary written to $RESULTS/summary.md"
