#!/usr/bin/env bash
# The test suite under AddressSanitizer and UndefinedBehaviorSanitizer (any report fails the
# test that made it), in ${CAC_SANITIZE_DIR:-build-sanitize}.
#
#   scripts/sanitize.sh           every test that can run instrumented
#   scripts/sanitize.sh --fast    the same without the tests labelled `slow` (scripts/test.sh,
#                                 and so CI, runs this mode)
#   scripts/sanitize.sh --thread  ThreadSanitizer instead (in ${CAC_TSAN_DIR:-build-tsan}), on
#                                 the tests where threads share an agent: queries and the
#                                 shield on one agent from many threads, and while another
#                                 thread trains it (scripts/test.sh runs this mode too)
#
# Left out of the ASan/UBSan runs: test_no_alloc (it replaces malloc, as ASan does),
# install_consumers (it links uninstrumented programs against the instrumented library),
# test_train_cartpole (the main job's training, too slow instrumented), test_resource_limits
# (ASan reserves more address space than the 2 GiB limit that test sets), format (no code
# runs), and Gemm.MatrixVectorSumsEachRowInTheDocumentedOrder: it checks the bits of the
# Release build's matrix-vector kernel, whose multiply-adds GCC fuses at -O3 but not all of
# them at -O2 or under UBSan (docs/testing.md). The ctypes tests run with the sanitizer
# runtimes preloaded into Python, leak checking off (the interpreter keeps memory at exit).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
if [[ "${1:-}" == "--thread" ]]; then
    build=${CAC_TSAN_DIR:-build-tsan}
    cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCAC_BUILD_BENCH=OFF \
        -DCAC_BUILD_EXAMPLES=OFF -DCMAKE_C_FLAGS=-fsanitize=thread \
        -DCMAKE_CXX_FLAGS=-fsanitize=thread -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread \
        -DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread >/dev/null
    cmake --build "$build" -j"$(nproc)" --target cac_unit_tests cac_abi_tests
    export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1"
    "$build"/tests/cac_unit_tests --gtest_filter='WeightBoard.*:ThreadPool*'
    "$build"/tests/cac_abi_tests --gtest_filter='*Concurren*'
    exit 0
fi
skip_labels=()
if [[ "${1:-}" == "--fast" ]]; then
    skip_labels=(-LE slow)
elif [[ -n "${1:-}" ]]; then
    echo "usage: scripts/sanitize.sh [--fast | --thread]" >&2
    exit 2
fi
build=${CAC_SANITIZE_DIR:-build-sanitize}
flags="-fsanitize=address,undefined -fno-omit-frame-pointer"
# The examples are built (their tests run) but not the benchmarks, which nothing runs here.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCAC_BUILD_BENCH=OFF \
    -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" -DCAC_TEST_TIMEOUT_SCALE=4 \
    >/dev/null
cmake --build "$build" -j"$(nproc)"
cd "$build"
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
left_out="test_no_alloc|install_consumers|test_train_cartpole|test_resource_limits|format"
left_out+="|Gemm\.MatrixVectorSumsEachRowInTheDocumentedOrder"
ASAN_OPTIONS=detect_leaks=1 ctest --output-on-failure -j"$(nproc)" --timeout 900 \
    "${skip_labels[@]}" -E "^(${left_out}|py_.*)$"
preload="$(gcc -print-file-name=libasan.so):$(gcc -print-file-name=libubsan.so)"
LD_PRELOAD=$preload ASAN_OPTIONS=detect_leaks=0 ctest --output-on-failure --timeout 900 \
    "${skip_labels[@]}" -R "^py_"
