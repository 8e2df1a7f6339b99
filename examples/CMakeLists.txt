foreach(name train_cartpole certify_cartpole certify_auv shield_cartpole shield_auv record_auv table2 auv_reactive
             query_precision auv_certificate_check)
  add_executable(${name} ${name}.c)
  set_target_properties(${name} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  target_compile_options(${name} PRIVATE -Wall -Wextra -pedantic)
  target_link_libraries(${name} PRIVATE cac m)
endforeach()

# draw_auv (SVG of recorded auv_pool episodes) reads JSON with nlohmann/json; only this tool
# uses it, the library does not.
find_package(nlohmann_json 3 QUIET)
if(nlohmann_json_FOUND)
  add_executable(draw_auv draw_auv.cpp)
  set_target_properties(draw_auv PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
                        CXX_EXTENSIONS OFF)
  target_compile_options(draw_auv PRIVATE -Wall -Wextra -pedantic)
  target_link_libraries(draw_auv PRIVATE nlohmann_json::nlohmann_json)
else()
  message(STATUS "nlohmann_json 3 not found (Debian: nlohmann-json3-dev): skipping draw_auv")
endif()

if(CAC_BUILD_TESTS)
  # The hand-written yardstick of Table II keeps its level on the evaluation layouts (82%).
  add_test(NAME test_auv_reactive COMMAND auv_reactive --episodes 100 --seed 1001)
  set_tests_properties(test_auv_reactive PROPERTIES PASS_REGULAR_EXPRESSION
                       "success (7[5-9]|8[0-9]|9[0-9]|100)%  collision (1?[0-9]|2[0-5])%")
  # The summary line's counts on a fresh agent: every episode and every state accounted for.
  add_test(NAME test_auv_certificate_check
           COMMAND auv_certificate_check --untrained --episodes 5 --seed 7)
  set_tests_properties(test_auv_certificate_check PROPERTIES PASS_REGULAR_EXPRESSION
                       "H 120: [0-9]+ doomed states.*\nepisodes 5  collisions [0-5]  states [1-9][0-9]*\n")
  add_test(NAME test_table2
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/test_table2.sh
                   $<TARGET_FILE:table2> ${CMAKE_CURRENT_BINARY_DIR}/test_table2)
  set_tests_properties(test_table2 PROPERTIES TIMEOUT 120)
  add_test(NAME test_train_cartpole
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/test_train_cartpole.sh
                   $<TARGET_FILE:train_cartpole> $<TARGET_FILE:certify_cartpole>
                   $<TARGET_FILE:shield_cartpole> $<TARGET_FILE:query_precision>
                   ${CMAKE_CURRENT_BINARY_DIR}/test_train_cartpole)
  set_tests_properties(test_train_cartpole PROPERTIES TIMEOUT 120)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  if(TARGET draw_auv AND Python3_FOUND)
    add_test(NAME test_draw_auv
             COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/test_draw_auv.sh
                     $<TARGET_FILE:record_auv> $<TARGET_FILE:draw_auv> ${Python3_EXECUTABLE}
                     ${CMAKE_CURRENT_BINARY_DIR}/test_draw_auv)
    set_tests_properties(test_draw_auv PROPERTIES TIMEOUT 60)
  else()
    message(STATUS "test_draw_auv skipped (needs draw_auv and a Python 3 interpreter)")
  endif()
endif()
