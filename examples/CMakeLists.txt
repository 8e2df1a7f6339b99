# What a host would copy: training (train_cartpole, custom_env: a host-defined environment,
# push_loop: the host's own loop), and the safety runtime (certify_* and shield_*). Each is a
# C99 program on the public header alone.
include(${PROJECT_SOURCE_DIR}/tests/examples/usage_test.cmake)

foreach(name train_cartpole certify_cartpole certify_auv shield_cartpole shield_auv custom_env
             push_loop)
  add_executable(${name} ${name}.c)
  set_target_properties(${name} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  target_compile_options(${name} PRIVATE -Wall -Wextra -pedantic)
  target_link_libraries(${name} PRIVATE cac m)
endforeach()

if(CAC_BUILD_TESTS)
  # The main job at tiny budgets, through certification, the shield and the half-precision
  # comparison (experiments/query_precision).
  add_test(NAME test_train_cartpole
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/test_train_cartpole.sh
                   $<TARGET_FILE:train_cartpole> $<TARGET_FILE:certify_cartpole>
                   $<TARGET_FILE:shield_cartpole> $<TARGET_FILE:query_precision>
                   ${CMAKE_CURRENT_BINARY_DIR}/test_train_cartpole)
  set_tests_properties(test_train_cartpole PROPERTIES TIMEOUT 120)
  # The host-defined double integrator at its defaults (seed 1): unsafe untrained, safe after
  # stage 1, at the goal after stage 2. Every seed of 1-5 reached 100% and 100% here.
  add_test(NAME test_custom_env COMMAND custom_env --out ${CMAKE_CURRENT_BINARY_DIR}/custom/agent.cac)
  set_tests_properties(test_custom_env PROPERTIES TIMEOUT 120 PASS_REGULAR_EXPRESSION
                       "before training: safe rate [0-4]?[0-9]\\.[0-9]%.*\nafter stage 1: safe rate (9[5-9]|100)\\.[0-9]%.*\nafter stage 2: safe rate (9[5-9]|100)\\.[0-9]%, at the goal (9[0-9]|100)\\.[0-9]%.*\nsaved ")
  # The push loop at its defaults: 6000 + 12000 transitions stored, a gradient step after each
  # but the first 500 (the agent's own count agrees, else the program fails), and safe and at
  # the goal after stage 2; then the count at another ratio.
  add_test(NAME test_push_loop COMMAND push_loop)
  set_tests_properties(test_push_loop PROPERTIES TIMEOUT 120 PASS_REGULAR_EXPRESSION
                       "after stage 1: safe rate (9[5-9]|100)\\.[0-9]%.*\nafter stage 2: safe rate (9[5-9]|100)\\.[0-9]%, at the goal (9[0-9]|100)\\.[0-9]%.*\nstored 18000 transitions, took 17500 gradient steps \\(the agent counts 17500\\)\n")
  add_test(NAME test_push_loop_ratio
           COMMAND push_loop --stage1 1k --stage2 1k --warmup 200 --update-every 3 --episodes 5)
  set_tests_properties(test_push_loop_ratio PROPERTIES TIMEOUT 60 PASS_REGULAR_EXPRESSION
                       "stored 2000 transitions, took 600 gradient steps \\(the agent counts 600\\)\n")

  # The shipped certificate in front of the pursuit controller on 200 layouts: at least half
  # of the unshielded collisions (57.0%) go (models/README.md).
  add_test(NAME test_shield_auv_model
           COMMAND shield_auv ${PROJECT_SOURCE_DIR}/models/auv_pool_previous_scan.cac
                   --env-options previous_scan=15)
  set_tests_properties(test_shield_auv_model PROPERTIES TIMEOUT 60 PASS_REGULAR_EXPRESSION
                       "unshielded: success [0-9.]+%  collision 57\\.0%\n  shielded:   success [0-9.]+%  collision (1?[0-9]|2[0-8])\\.[0-9]%")

  # Its pair counts, --nominal in front of the certificate's own policy, and a refusal.
  add_test(NAME test_shield_auv_nominal
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/test_shield_auv.sh
                   $<TARGET_FILE:shield_auv> ${PROJECT_SOURCE_DIR}/models
                   ${CMAKE_CURRENT_BINARY_DIR}/test_shield_auv)
  set_tests_properties(test_shield_auv_nominal PROPERTIES TIMEOUT 120)

  # The helpers every program parses its arguments with.
  add_executable(test_example_util ${PROJECT_SOURCE_DIR}/tests/examples/test_example_util.c)
  set_target_properties(test_example_util PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  target_compile_options(test_example_util PRIVATE -Wall -Wextra -pedantic)
  target_link_libraries(test_example_util PRIVATE cac m)
  add_test(NAME test_example_util
           COMMAND test_example_util ${CMAKE_CURRENT_BINARY_DIR}/example_util_work)
  set_tests_properties(test_example_util PROPERTIES TIMEOUT 30)

  cac_usage_test(train_cartpole --stage1)
  cac_usage_test(certify_cartpole --certify-steps agent.cac)
  cac_usage_test(certify_auv --horizon agent.cac)
  cac_usage_test(shield_cartpole --episodes certificate.cac)
  cac_usage_test(shield_auv --layouts certificate.cac)
  cac_usage_test(custom_env --stage2)
  cac_usage_test(push_loop --update-every)
endif()

cac_scale_test_timeouts()
