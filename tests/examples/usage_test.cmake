# cac_usage_test(TARGET [NUMBER_OPTION [ARGS...]]): the ctest test usage_TARGET, which checks
# that the program parses its arguments as every program of examples/, experiments/ and tools/
# does (examples/example_util.h): --help prints a usage text and exits 0, an unknown option
# exits 2, and, with NUMBER_OPTION, a malformed number for it exits 2 with a message naming
# the option. ARGS are the other arguments of that call (a program may need an input file
# named; the number is refused before anything is read).
function(cac_usage_test target)
  if(NOT CAC_BUILD_TESTS)
    return()
  endif()
  add_test(NAME usage_${target}
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/test_usage.sh
                   $<TARGET_FILE:${target}> ${ARGN})
  set_tests_properties(usage_${target} PROPERTIES TIMEOUT 30)
endfunction()

# The same for a script of the source tree (--help only).
function(cac_usage_test_script name path)
  if(NOT CAC_BUILD_TESTS)
    return()
  endif()
  add_test(NAME usage_${name} COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/test_usage.sh
                                      ${path})
  set_tests_properties(usage_${name} PROPERTIES TIMEOUT 30)
endfunction()
