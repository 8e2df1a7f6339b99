find_package(GTest REQUIRED)
include(GoogleTest)

# Every test carries a label for its kind, so a part of the suite runs alone: `ctest -L unit`,
# `abi`, `c`, `python`, `examples`, `format` (docs/testing.md). The tests that take more than
# about ten seconds on two cores carry `slow` as well (the end of this file), so `ctest -LE slow`
# runs all the others.

# Unit tests of the core (internal API), one binary; unit/ has a folder per layer of the
# library (common, nn, rl, loop, sim), as docs/design.md cuts it.
file(GLOB CAC_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*/*.cpp)
add_executable(cac_unit_tests ${CAC_UNIT_TESTS})
target_link_libraries(cac_unit_tests PRIVATE cac_core GTest::gtest_main)
target_compile_options(cac_unit_tests PRIVATE ${CAC_WARNINGS})
# Discovered at build time, so cac_scale_test_timeouts() below does not see them.
math(EXPR cac_gtest_timeout "300 * ${CAC_TEST_TIMEOUT_SCALE}")
gtest_discover_tests(cac_unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${cac_gtest_timeout}
                     LABELS unit)

# core/nn/half.cpp once more for each instruction set it has a path for (x86-64-v3: AVX2, F16C
# and FMA; the x86-64 baseline: scalar), each in a namespace of its own, so that the unit
# tests check every path whatever this build's -march (tests/unit/nn/test_half.cpp).
foreach(variant "v3;x86-64-v3" "base;x86-64")
  list(GET variant 0 tag)
  list(GET variant 1 march)
  add_library(cac_half_${tag} OBJECT ${PROJECT_SOURCE_DIR}/core/nn/half.cpp)
  target_compile_options(cac_half_${tag} PRIVATE -march=${march} ${CAC_WARNINGS})
  target_compile_definitions(cac_half_${tag} PRIVATE CAC_HALF_NAMESPACE=cac_half_${tag})
  target_include_directories(cac_half_${tag} PRIVATE ${PROJECT_SOURCE_DIR})
  target_sources(cac_unit_tests PRIVATE $<TARGET_OBJECTS:cac_half_${tag}>)
endforeach()

# Tests through the public header and the shared library, as a host uses them.
file(GLOB CAC_ABI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/abi/*.cpp)
if(CAC_ABI_TESTS)
  add_executable(cac_abi_tests ${CAC_ABI_TESTS})
  target_link_libraries(cac_abi_tests PRIVATE cac GTest::gtest_main)
  target_compile_options(cac_abi_tests PRIVATE ${CAC_WARNINGS})
  gtest_discover_tests(cac_abi_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${cac_gtest_timeout}
                       LABELS abi)
endif()

# Plain C99 programs against the public header.
file(GLOB CAC_C_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/c/*.c)
foreach(src ${CAC_C_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  set_target_properties(${name} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  target_compile_options(${name} PRIVATE -Wall -Wextra -pedantic -Werror)
  target_link_libraries(${name} PRIVATE cac m Threads::Threads)
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES TIMEOUT 300 LABELS c)
endforeach()

# Python ctypes tests load the built shared library.
find_package(Python3 COMPONENTS Interpreter)
file(GLOB CAC_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
# test_package.py and test_plot.py are pytest suites, registered below.
list(FILTER CAC_PY_TESTS EXCLUDE REGEX "/test_(package|plot)\\.py$")
if(Python3_FOUND)
  foreach(src ${CAC_PY_TESTS})
    get_filename_component(name ${src} NAME_WE)
    add_test(NAME py_${name} COMMAND ${Python3_EXECUTABLE} ${src})
    set_tests_properties(py_${name} PROPERTIES TIMEOUT 300 LABELS python
                         ENVIRONMENT "CAC_LIBRARY=$<TARGET_FILE:cac>")
  endforeach()
endif()

# The Python package (python/cac) through pytest. It needs pytest and numpy (Debian:
# python3-pytest, python3-numpy), which live in Debian's interpreter: the python3 found
# first may be another one (e.g. pyenv's), so the first of the two that imports both runs
# it; with neither, the test is not registered. pytest's exit code 5 (no test collected)
# fails like any nonzero code, and the message it prints then fails the test too.
set(CAC_PYTEST_PYTHON "")
foreach(py ${Python3_EXECUTABLE} /usr/bin/python3)
  if(NOT CAC_PYTEST_PYTHON AND EXISTS "${py}")
    execute_process(COMMAND "${py}" -c "import pytest, numpy" RESULT_VARIABLE py_rc
                    OUTPUT_QUIET ERROR_QUIET)
    if(py_rc EQUAL 0)
      set(CAC_PYTEST_PYTHON "${py}")
    endif()
  endif()
endforeach()
if(CAC_PYTEST_PYTHON)
  add_test(NAME py_package
           COMMAND ${CAC_PYTEST_PYTHON} -m pytest -q -p no:cacheprovider
                   tests/python/test_package.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(py_package PROPERTIES TIMEOUT 300 LABELS "python;slow"
                       FAIL_REGULAR_EXPRESSION "no tests ran"
                       ENVIRONMENT "CAC_LIBRARY=$<TARGET_FILE:cac>;PYTHONPATH=${PROJECT_SOURCE_DIR}/python")
  # The picture tool (tools/plot.py); its tests skip without matplotlib (Debian:
  # python3-matplotlib), which ctest then reports as a skipped test.
  add_test(NAME py_plot
           COMMAND ${CAC_PYTEST_PYTHON} -m pytest -q -rs -p no:cacheprovider
                   tests/python/test_plot.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(py_plot PROPERTIES TIMEOUT 300 LABELS "python;slow"
                       FAIL_REGULAR_EXPRESSION "no tests ran"
                       SKIP_REGULAR_EXPRESSION "SKIPPED.*matplotlib absent"
                       ENVIRONMENT "CAC_LIBRARY=$<TARGET_FILE:cac>;PYTHONPATH=${PROJECT_SOURCE_DIR}/python")
else()
  message(STATUS "py_package not registered: no python3 imports pytest and numpy "
                 "(apt-get install python3-pytest python3-numpy)")
endif()

# The hot paths allocate nothing (malloc is interposed, so this is its own program).
add_executable(test_no_alloc alloc/test_no_alloc.cpp)
target_link_libraries(test_no_alloc PRIVATE cac)
target_compile_options(test_no_alloc PRIVATE ${CAC_WARNINGS})
add_test(NAME test_no_alloc COMMAND test_no_alloc)
set_tests_properties(test_no_alloc PROPERTIES TIMEOUT 300 LABELS abi)
# The README's host programs compile as written, against the header and the library.
add_test(NAME readme_program
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/examples/test_readme_program.sh
                 ${CMAKE_C_COMPILER} ${PROJECT_SOURCE_DIR} $<TARGET_FILE_DIR:cac>
                 ${CMAKE_CURRENT_BINARY_DIR}/readme_program)
set_tests_properties(readme_program PROPERTIES TIMEOUT 120 LABELS examples)

add_subdirectory(experiments)  # the Table II sweep and the experiment tools (tests/experiments/)

# The one .clang-format over every C and C++ file of the repository; the test names the files
# that differ, and is skipped (exit 77) where clang-format is not installed.
add_test(NAME format COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_format.sh
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(format PROPERTIES TIMEOUT 300 LABELS format SKIP_RETURN_CODE 77)

# The programs' own tests are registered beside them (examples/, experiments/, tools/); they
# get their label from here, by directory, so those files need not repeat it.
set(CAC_PROGRAM_DIRS tools)  # tools/ is built either way
if(CAC_BUILD_EXAMPLES)
  list(APPEND CAC_PROGRAM_DIRS examples experiments)
endif()
foreach(dir ${CAC_PROGRAM_DIRS})
  if(EXISTS ${PROJECT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    set_property(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir} APPEND PROPERTY LABELS examples)
  endif()
endforeach()

# `slow` on top of the kind's label for tests defined elsewhere: the gtest cases exist only
# once ctest reads the files their discovery wrote after the build, and the examples' tests
# are registered in examples/. ctest includes this file after both (a name listed here that
# no longer exists is ignored); this directory's own slow tests say so where they are added.
set(CAC_SLOW_TESTS  # name, then its kind's label
    RestrictCos.RandomPairsAreOptimal unit RestrictDot.RandomPairsAreOptimal unit
    Learning.StageOneReachesASafeRateOnCartpole abi
    test_table2 examples test_train_cartpole examples)
set(CAC_SLOW_LABELS_FILE ${CMAKE_CURRENT_BINARY_DIR}/slow_labels.cmake)
file(WRITE ${CAC_SLOW_LABELS_FILE} "")
list(LENGTH CAC_SLOW_TESTS n)
math(EXPR last "${n} - 1")
foreach(i RANGE 0 ${last} 2)
  math(EXPR k "${i} + 1")
  list(GET CAC_SLOW_TESTS ${i} test)
  list(GET CAC_SLOW_TESTS ${k} kind)
  file(APPEND ${CAC_SLOW_LABELS_FILE}
       "set_tests_properties([=[${test}]=] PROPERTIES LABELS \"${kind};slow\")\n")
endforeach()
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CAC_SLOW_LABELS_FILE})

cac_scale_test_timeouts()
