# Google Benchmark programs of the hot paths, through the public C API only (they link the
# shared library, as a host does). Run them all, with the PyTorch reference, through
# bench/run_benchmarks.sh.
find_package(benchmark REQUIRED)

add_executable(cac_bench bench_cac.cpp)
target_link_libraries(cac_bench PRIVATE cac benchmark::benchmark)
target_compile_options(cac_bench PRIVATE ${CAC_WARNINGS})

# The AUV pool's scan and step (internal API, so it links cac_core).
add_executable(cac_bench_auv bench_auv.cpp)
target_link_libraries(cac_bench_auv PRIVATE cac_core cac benchmark::benchmark)
target_compile_options(cac_bench_auv PRIVATE ${CAC_WARNINGS})

# The matrix products at the networks' shapes beside Eigen's own (internal API: cac_core).
add_executable(cac_bench_gemm bench_gemm.cpp)
target_link_libraries(cac_bench_gemm PRIVATE cac_core benchmark::benchmark ${CMAKE_DL_LIBS})
target_compile_options(cac_bench_gemm PRIVATE ${CAC_WARNINGS})
