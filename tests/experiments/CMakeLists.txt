# The Table II sweep through Dask distributed (experiments/sweep/): two local workers, two
# seeds, 2000 environment steps per variant, stopped, resumed and run again, then the table
# over seeds. Dask lives in Debian's interpreter (python3-distributed): the python3 found
# first may be another one (e.g. pyenv's), so the first of the two that imports distributed
# runs it. With neither, the test still runs and reports itself skipped (exit code 77).
if(TARGET table2)
  set(CAC_SWEEP_PYTHON "")
  foreach(py /usr/bin/python3 ${Python3_EXECUTABLE})
    if(NOT CAC_SWEEP_PYTHON AND EXISTS "${py}")
      execute_process(COMMAND "${py}" -c "import distributed" RESULT_VARIABLE py_rc
                      OUTPUT_QUIET ERROR_QUIET)
      if(py_rc EQUAL 0)
        set(CAC_SWEEP_PYTHON "${py}")
      endif()
    endif()
  endforeach()
  if(NOT CAC_SWEEP_PYTHON)
    message(STATUS "experiments_table2_sweep will skip: no python3 imports distributed "
                   "(apt-get install python3-distributed)")
    foreach(py /usr/bin/python3 ${Python3_EXECUTABLE})
      if(NOT CAC_SWEEP_PYTHON AND EXISTS "${py}")
        set(CAC_SWEEP_PYTHON "${py}")
      endif()
    endforeach()
  endif()
  if(CAC_SWEEP_PYTHON)
    add_test(NAME experiments_table2_sweep
             COMMAND ${CAC_SWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_table2_sweep.py
                     --table2 $<TARGET_FILE:table2>
                     --work ${CMAKE_CURRENT_BINARY_DIR}/table2_sweep)
    # Two worker processes, each running one table2 at a time; about a minute (so "slow").
    set_tests_properties(experiments_table2_sweep PROPERTIES TIMEOUT 300 PROCESSORS 2 LABELS "examples;slow"
                         SKIP_RETURN_CODE 77)
  endif()
endif()

# What the certificate sees of a change of policy (experiments/auv_policy_change.py) and
# what one command changes (experiments/auv_action_effect.py) on the shipped stage-1 agent,
# through the package; they need numpy. Named py_* like the other Python tests, so that
# scripts/sanitize.sh runs them with the sanitizer runtimes preloaded.
if(CAC_PYTEST_PYTHON)
  foreach(tool auv_policy_change auv_action_effect auv_evaluate)
    add_test(NAME py_${tool}
             COMMAND ${CAC_PYTEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_${tool}.py)
    set_tests_properties(py_${tool} PROPERTIES TIMEOUT 300 LABELS python
                         ENVIRONMENT "CAC_LIBRARY=$<TARGET_FILE:cac>;PYTHONPATH=${PROJECT_SOURCE_DIR}/python")
  endforeach()
endif()

cac_scale_test_timeouts()
