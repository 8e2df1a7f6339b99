# C-side packaging of cac: the run-time loader (cac_loader), pkg-config and CMake package
# files, and their tests.
include(CMakePackageConfigHelpers)

set(CAC_LOADER_C_FLAGS $<$<C_COMPILER_ID:GNU,Clang,AppleClang>:-Wall -Wextra -pedantic>)

# ---- run-time loader ------------------------------------------------------------------
add_library(cac_loader STATIC cac_loader.c)
set_target_properties(cac_loader PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                      C_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
target_include_directories(cac_loader PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/include)
target_compile_options(cac_loader PRIVATE ${CAC_LOADER_C_FLAGS})
target_link_libraries(cac_loader PUBLIC ${CMAKE_DL_LIBS})

# Hosts compile the loader into their program: install its source next to cac.h.
install(FILES cac_loader.h cac_loader.c DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cac)

# ---- pkg-config -----------------------------------------------------------------------
# Relocatable: paths are relative to the .pc file's folder, so the tree also works when
# installed with `cmake --install --prefix OTHER` or moved.
set(CAC_PC_DIR ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
  set(CAC_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
  set(CAC_PC_LIBDIR "${CMAKE_INSTALL_FULL_LIBDIR}")
  set(CAC_PC_INCLUDEDIR "${CMAKE_INSTALL_FULL_INCLUDEDIR}")
else()
  # "../.." for lib/pkgconfig, one more level for lib/<multiarch>/pkgconfig
  file(RELATIVE_PATH _cac_pc_up "/p/${CAC_PC_DIR}" "/p")
  string(REGEX REPLACE "/$" "" _cac_pc_up "${_cac_pc_up}")
  set(CAC_PC_PREFIX "\${pcfiledir}/${_cac_pc_up}")
  set(CAC_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
  set(CAC_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
endif()
configure_file(cac.pc.in ${CMAKE_CURRENT_BINARY_DIR}/cac.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/cac.pc DESTINATION ${CAC_PC_DIR})

# ---- CMake package: find_package(cac) -> cac::cac -------------------------------------
set(CAC_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/cac)
install(EXPORT cacTargets NAMESPACE cac:: DESTINATION ${CAC_CMAKE_DIR})
configure_package_config_file(cacConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/cacConfig.cmake
                              INSTALL_DESTINATION ${CAC_CMAKE_DIR}
                              PATH_VARS CMAKE_INSTALL_INCLUDEDIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/cacConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/cacConfig.cmake
        ${CMAKE_CURRENT_BINARY_DIR}/cacConfigVersion.cmake DESTINATION ${CAC_CMAKE_DIR})

# ---- tests ----------------------------------------------------------------------------
if(CAC_BUILD_TESTS)
  # The top level enables testing after this folder is added; enable it here too so these
  # tests are registered.
  enable_testing()

  # Stand-in libraries exporting only cac_version(), for the loader's failure paths.
  set(_cac_fake_args)
  set(_cac_fake_kinds partial major minor)
  foreach(kind ${_cac_fake_kinds})
    list(FIND _cac_fake_kinds ${kind} _cac_fake_index)
    add_library(cac_loader_fake_${kind} MODULE test_loader_fake.c)
    target_include_directories(cac_loader_fake_${kind} PRIVATE ${PROJECT_SOURCE_DIR}/include)
    target_compile_definitions(cac_loader_fake_${kind} PRIVATE
                               CAC_LOADER_FAKE_KIND=${_cac_fake_index})
    list(APPEND _cac_fake_args "${kind}=$<TARGET_FILE:cac_loader_fake_${kind}>")
  endforeach()

  add_executable(c_loader test_loader.c)
  set_target_properties(c_loader PROPERTIES OUTPUT_NAME test_loader C_STANDARD 99
                        C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_options(c_loader PRIVATE ${CAC_LOADER_C_FLAGS}
                         $<$<C_COMPILER_ID:GNU,Clang,AppleClang>:-Werror>)
  target_link_libraries(c_loader PRIVATE cac_loader)
  # Not linked, but loaded: build it with the test.
  add_dependencies(c_loader cac)
  foreach(kind ${_cac_fake_kinds})
    add_dependencies(c_loader cac_loader_fake_${kind})
  endforeach()
  add_test(NAME c_loader COMMAND c_loader $<TARGET_FILE:cac> ${_cac_fake_args} default)
  set_tests_properties(c_loader PROPERTIES TIMEOUT 60 LABELS c
                       ENVIRONMENT "LD_LIBRARY_PATH=$<TARGET_FILE_DIR:cac>")
  # The table names every function of cac.h (cac.h may gain calls; the loader must follow).
  add_test(NAME c_loader_coverage
           COMMAND ${CMAKE_COMMAND} -DHEADER=${PROJECT_SOURCE_DIR}/include/cac/cac.h
                   -DLOADER=${CMAKE_CURRENT_SOURCE_DIR}/cac_loader.c
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_loader_coverage.cmake)
  set_tests_properties(c_loader_coverage PROPERTIES LABELS c)

  # Installs the build tree into a scratch prefix and builds consumers against it: one with
  # pkg-config, one with find_package(cac) that also compiles the installed loader.
  find_program(CAC_PKG_CONFIG NAMES pkg-config pkgconf)
  mark_as_advanced(CAC_PKG_CONFIG)
  add_test(NAME install_consumers
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_consumers
                   -DCONFIG=$<CONFIG> -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
                   -DC_COMPILER=${CMAKE_C_COMPILER} -DPKG_CONFIG=${CAC_PKG_CONFIG}
                   -DGENERATOR=${CMAKE_GENERATOR} -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM}
                   -DVERSION=${PROJECT_VERSION}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/test_install.cmake)
  set_tests_properties(install_consumers PROPERTIES TIMEOUT 300 LABELS c)
endif()

cac_scale_test_timeouts()
