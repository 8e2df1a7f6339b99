# Developer tools built from the library's internals.
add_executable(options_doc options_doc.cpp)
target_compile_options(options_doc PRIVATE ${CAC_WARNINGS})
target_link_libraries(options_doc PRIVATE cac_core)
