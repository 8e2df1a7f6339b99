# libFuzzer targets (clang only), built by scripts/fuzz.sh in a build of their own whose
# every object carries -fsanitize=fuzzer-no-link,address,undefined.
foreach(target fuzz_load fuzz_options)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE cac_core)
  target_compile_options(${target} PRIVATE ${CAC_WARNINGS})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
# The seed corpus's generator (a plain program; its output is committed).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE cac_core)
target_link_options(fuzz_make_seeds PRIVATE -fsanitize=address,undefined)
