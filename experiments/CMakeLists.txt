# Experiment runners: programs that train and measure for docs/experiments/README.md, through the
# public header as a host would (table2.sh, table1.sh, table1_defaults.sh and sweep/ drive them).
include(${PROJECT_SOURCE_DIR}/tests/examples/usage_test.cmake)

foreach(name table1_defaults table2 auv_reactive auv_certificate_check query_precision)
  add_executable(${name} ${name}.c)
  set_target_properties(${name} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  target_compile_options(${name} PRIVATE -Wall -Wextra -pedantic)
  target_link_libraries(${name} PRIVATE cac m)
endforeach()

if(CAC_BUILD_TESTS)
  # The hand-written yardstick of Table II keeps its level on the evaluation layouts (82%).
  add_test(NAME test_auv_reactive COMMAND auv_reactive --episodes 100 --seed 1001)
  set_tests_properties(test_auv_reactive PROPERTIES PASS_REGULAR_EXPRESSION
                       "success (7[5-9]|8[0-9]|9[0-9]|100)%  collision (1?[0-9]|2[0-5])%")
  # The rule ignores a previous scan (the ablation's sweep runs it): the same line as without.
  # 18 beams make an observation of the same size, and are refused.
  add_test(NAME test_auv_reactive_previous_scan
           COMMAND bash -c "test \"$($0 --episodes 20 --seed 1001)\" = \"$($0 --episodes 20 --seed 1001 --env-options previous_scan=15)\""
                   $<TARGET_FILE:auv_reactive>)
  add_test(NAME test_auv_reactive_beams COMMAND auv_reactive --env-options beams=18)
  set_tests_properties(test_auv_reactive_beams PROPERTIES PASS_REGULAR_EXPRESSION
                       "--env-options: the rule needs 9 beams, got 18")
  # The summary line's counts on a fresh agent: every episode and every state accounted for.
  add_test(NAME test_auv_certificate_check
           COMMAND auv_certificate_check --untrained --episodes 5 --seed 7)
  set_tests_properties(test_auv_certificate_check PROPERTIES PASS_REGULAR_EXPRESSION
                       "H 120: [0-9]+ doomed states.*\nepisodes 5  collisions [0-5]  states [1-9][0-9]*\n")
  # The Table II runner at a tiny budget; its results folder is made by table2 itself.
  add_test(NAME test_table2
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/test_table2.sh
                   $<TARGET_FILE:table2> ${CMAKE_CURRENT_BINARY_DIR}/test_table2)
  set_tests_properties(test_table2 PROPERTIES TIMEOUT 120)

  # The Table I grid runner at a tiny budget: the table, and a resume that trains nothing.
  # Its limit leaves room for a machine that runs other work beside the suite.
  add_test(NAME test_table1_defaults
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/test_table1_defaults.sh
                   ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/test_table1_defaults)
  set_tests_properties(test_table1_defaults PROPERTIES TIMEOUT 600)

  cac_usage_test(table1_defaults --stage2)
  cac_usage_test_script(table1_defaults.sh ${CMAKE_CURRENT_SOURCE_DIR}/table1_defaults.sh)
  cac_usage_test(table2 --checkpoint-every --dir unused --variant stage1)
  cac_usage_test(auv_reactive --episodes)
  cac_usage_test(auv_certificate_check --episodes --untrained)
  cac_usage_test(query_precision --seed agent.cac cartpole)
  cac_usage_test_script(table1.sh ${CMAKE_CURRENT_SOURCE_DIR}/table1.sh)
  cac_usage_test_script(table2.sh ${CMAKE_CURRENT_SOURCE_DIR}/table2.sh)
endif()

cac_scale_test_timeouts()
