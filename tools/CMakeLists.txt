# Developer and picture tools. options_doc is built from the library's internals; record_auv
# (auv_pool episodes as JSON) goes through the public header; draw_auv (those episodes as SVG)
# needs no library at all. tools/plot.py and tools/cacplot/ draw the PNG figures.
include(${PROJECT_SOURCE_DIR}/tests/examples/usage_test.cmake)

add_executable(options_doc options_doc.cpp)
target_compile_options(options_doc PRIVATE ${CAC_WARNINGS})
target_link_libraries(options_doc PRIVATE cac_core)

add_executable(record_auv record_auv.c)
set_target_properties(record_auv PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_options(record_auv PRIVATE -Wall -Wextra -pedantic)
target_link_libraries(record_auv PRIVATE cac m)

# draw_auv reads JSON with nlohmann/json; only this tool uses it, the library does not.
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
  cac_usage_test(options_doc)
  cac_usage_test(record_auv --episodes --untrained ep)
  if(TARGET draw_auv)
    cac_usage_test(draw_auv)
  endif()
endif()

cac_scale_test_timeouts()
