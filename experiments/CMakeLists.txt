# Experiment runners: programs that train and measure for docs/experiments/, through the
# public header as a host would.
foreach(name table1_defaults)
  add_executable(${name} ${name}.c)
  set_target_properties(${name} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  target_compile_options(${name} PRIVATE -Wall -Wextra -pedantic)
  target_link_libraries(${name} PRIVATE cac m)
endforeach()
