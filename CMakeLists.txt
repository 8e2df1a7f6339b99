cmake_minimum_required(VERSION 3.18)
project(cac VERSION 0.3.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CAC_BUILD_TESTS "Build the test suite" ON)
option(CAC_BUILD_BENCH "Build the benchmarks" ON)
option(CAC_BUILD_EXAMPLES "Build the examples" ON)
option(CAC_BUILD_FUZZ "Build the libFuzzer targets (clang; see scripts/fuzz.sh)" OFF)

include(GNUInstallDirs)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fcl 0.7 REQUIRED)

# Matrix products run on Eigen's kernels (core/nn/gemm.h says why not a BLAS); they are only
# fast when compiled for the machine's vector units. The default builds for the machine it
# builds on; set CAC_MARCH to a baseline (e.g. x86-64-v3) for binaries that must run on
# other CPUs, or to "" for the compiler's default.
set(CAC_MARCH "native" CACHE STRING "-march= value for the library (empty: compiler default)")
include(CheckCXXCompilerFlag)
set(CAC_ARCH_FLAGS "")
if(CAC_MARCH)
  check_cxx_compiler_flag("-march=${CAC_MARCH}" CAC_HAS_MARCH)
  if(CAC_HAS_MARCH)
    set(CAC_ARCH_FLAGS "-march=${CAC_MARCH}")
  else()
    message(WARNING "-march=${CAC_MARCH} is not supported; building for the default target")
  endif()
endif()

set(CAC_WARNINGS -Wall -Wextra)

# The library's layers (docs/design.md states the rule): each is a static library built
# against an include root that holds only itself and the layers below it, so an include
# against the rule does not compile.
#   core/common  <- core/nn <- core/rl <- core/loop <- capi
#   core/common  <- sim      <- core/loop
set(CAC_LAYER_ROOTS ${CMAKE_BINARY_DIR}/layers)
function(cac_layer name dir)
  cmake_parse_arguments(L "" "" "SOURCES;SEES;LINKS" ${ARGN})
  list(TRANSFORM L_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/${dir}/ OUTPUT_VARIABLE sources)
  set(root ${CAC_LAYER_ROOTS}/${name})
  foreach(seen ${dir} ${L_SEES})
    get_filename_component(parent ${root}/${seen} DIRECTORY)
    file(MAKE_DIRECTORY ${parent})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${seen} ${root}/${seen} SYMBOLIC)
  endforeach()
  add_library(cac_${name} STATIC ${sources})
  set_target_properties(cac_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON
                        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(cac_${name} PRIVATE ${root} ${PROJECT_SOURCE_DIR}/include)
  # -fno-math-errno: the library never reads errno after a math call, and with it set sqrt
  # and friends cannot be vectorized (Adam's update loop).
  target_compile_options(cac_${name} PRIVATE ${CAC_WARNINGS} -fno-math-errno
                         PUBLIC ${CAC_ARCH_FLAGS})
  target_compile_definitions(cac_${name} PUBLIC EIGEN_NO_DEBUG EIGEN_DONT_PARALLELIZE)
  target_link_libraries(cac_${name} PUBLIC ${L_LINKS})
endfunction()

cac_layer(common core/common
  SOURCES options.cpp serialize.cpp thread_pool.cpp vector_math.cpp
  LINKS Threads::Threads)
cac_layer(nn core/nn
  SOURCES adam.cpp gemm.cpp gemm_tiles.cpp half.cpp mlp.cpp
  SEES core/common LINKS cac_common)
cac_layer(rl core/rl
  SOURCES agent.cpp agent_config.cpp agent_io.cpp agent_options.cpp agent_query.cpp
          agent_safety.cpp agent_step_check.cpp agent_targets.cpp agent_update.cpp
          memory_budget.cpp replay_buffer.cpp restrict.cpp weight_board.cpp
  SEES core/common core/nn LINKS cac_nn)
cac_layer(sim sim
  SOURCES auv_pool.cpp auv_world.cpp cartpole.cpp custom_env.cpp env.cpp episode.cpp
          registry.cpp
  SEES core/common LINKS cac_common)
cac_layer(loop core/loop
  SOURCES calibrate.cpp calibration_stats.cpp certify.cpp stage2_gate.cpp trainer.cpp
  SEES core/common core/nn core/rl sim LINKS cac_rl cac_sim)
# Only the matrix products use Eigen and only the AUV pool uses FCL.
target_link_libraries(cac_nn PRIVATE Eigen3::Eigen)
target_link_libraries(cac_sim PRIVATE fcl)
# glibc's vector math library (part of libc6), for core/common/vector_math.cpp's AVX-512 path.
find_library(CAC_MVEC_LIBRARY mvec)
if(CAC_MVEC_LIBRARY)
  target_compile_definitions(cac_common PRIVATE CAC_HAVE_MVEC)
  target_link_libraries(cac_common PUBLIC ${CAC_MVEC_LIBRARY})
endif()

# Every layer, with the whole tree as include root: for the unit tests, benchmarks, fuzz
# targets and tools, which reach internal functions.
add_library(cac_core INTERFACE)
target_include_directories(cac_core INTERFACE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(cac_core INTERFACE cac_loop Eigen3::Eigen)

set(CAC_CAPI_SOURCES agent_api.cpp env_api.cpp library.cpp safety_api.cpp)
list(TRANSFORM CAC_CAPI_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/capi/)
add_library(cac SHARED ${CAC_CAPI_SOURCES})
set_target_properties(cac PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_definitions(cac PRIVATE CAC_BUILDING_LIBRARY)
target_compile_options(cac PRIVATE ${CAC_WARNINGS})
target_include_directories(cac PRIVATE ${PROJECT_SOURCE_DIR})
target_include_directories(cac PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Only cac_* leaves the library: the version script hides the static C++ runtime pieces and
# anything else a dependency would export.
target_link_libraries(cac PRIVATE cac_core)
target_link_options(cac PRIVATE "-Wl,--version-script=${PROJECT_SOURCE_DIR}/capi/cac.map"
                    "-Wl,--no-undefined")
set_property(TARGET cac APPEND PROPERTY LINK_DEPENDS ${PROJECT_SOURCE_DIR}/capi/cac.map)

install(TARGETS cac EXPORT cacTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/cac DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# An instrumented build runs every test several times slower, so scripts/sanitize.sh scales
# each test's TIMEOUT by this factor instead of every limit being set for the slowest build.
# Each folder that registers tests calls cac_scale_test_timeouts() after them (CMake 3.25
# sets a test's properties only in its own folder).
set(CAC_TEST_TIMEOUT_SCALE 1 CACHE STRING "factor on the TIMEOUT of every registered test")
if(NOT CAC_TEST_TIMEOUT_SCALE MATCHES "^[1-9][0-9]*$")
  message(FATAL_ERROR "CAC_TEST_TIMEOUT_SCALE must be a whole number >= 1, not "
                      "'${CAC_TEST_TIMEOUT_SCALE}'")
endif()
function(cac_scale_test_timeouts)
  if(CAC_TEST_TIMEOUT_SCALE EQUAL 1)
    return()
  endif()
  get_property(tests DIRECTORY PROPERTY TESTS)
  foreach(test IN LISTS tests)
    get_test_property(${test} TIMEOUT limit)
    if(limit)
      math(EXPR limit "${limit} * ${CAC_TEST_TIMEOUT_SCALE}")
      set_tests_properties(${test} PROPERTIES TIMEOUT ${limit})
    endif()
  endforeach()
endfunction()

# Before the subdirectories: examples/ registers tests of its own programs.
if(CAC_BUILD_TESTS)
  enable_testing()
endif()

if(EXISTS ${PROJECT_SOURCE_DIR}/bindings-c/CMakeLists.txt)
  add_subdirectory(bindings-c)
endif()
if(CAC_BUILD_EXAMPLES AND EXISTS ${PROJECT_SOURCE_DIR}/examples/CMakeLists.txt)
  add_subdirectory(examples)
endif()
if(CAC_BUILD_EXAMPLES AND EXISTS ${PROJECT_SOURCE_DIR}/experiments/CMakeLists.txt)
  add_subdirectory(experiments)
endif()
add_subdirectory(tools)
if(CAC_BUILD_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(CAC_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(CAC_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
