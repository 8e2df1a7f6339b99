# Test `install_consumers`, run with `cmake -P`: installs the build tree BUILD_DIR into a
# scratch prefix under WORK_DIR, then builds and runs two consumers against the installed
# tree only: a C program compiled with `pkg-config --cflags --libs cac`, and a CMake project
# using find_package(cac) (cac::cac, the version check, and the installed loader source).
#
# -D variables: BUILD_DIR, WORK_DIR, LIBDIR (CMAKE_INSTALL_LIBDIR), C_COMPILER, VERSION;
# optional: CONFIG, PKG_CONFIG (the pkg-config part is skipped without it), GENERATOR,
# MAKE_PROGRAM.
cmake_minimum_required(VERSION 3.18)

foreach(var BUILD_DIR WORK_DIR LIBDIR C_COMPILER VERSION)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "test_install.cmake: -D${var}=... is required")
  endif()
endforeach()

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "${what} failed (${rc}): ${cmd}\n${out}\n${err}")
  endif()
  message(STATUS "${what}: ok")
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

set(prefix ${WORK_DIR}/prefix)
set(libdir ${prefix}/${LIBDIR})
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
unset(ENV{DESTDIR})

set(config_args)
if(CONFIG)
  set(config_args --config ${CONFIG})
endif()
run("install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix} ${config_args})

foreach(file include/cac/cac.h include/cac/cac_loader.h include/cac/cac_loader.c
             ${LIBDIR}/libcac.so.0 ${LIBDIR}/pkgconfig/cac.pc
             ${LIBDIR}/cmake/cac/cacConfig.cmake ${LIBDIR}/cmake/cac/cacConfigVersion.cmake
             ${LIBDIR}/cmake/cac/cacTargets.cmake)
  if(NOT EXISTS ${prefix}/${file})
    message(FATAL_ERROR "not installed: ${prefix}/${file}")
  endif()
endforeach()

# The consumers see only the installed tree.
set(ENV{LD_LIBRARY_PATH} "${libdir}")

file(WRITE ${WORK_DIR}/direct.c [=[
#include <cac/cac.h>
#include <stdio.h>
int main(void) {
    int v = cac_version();
    const char *s = cac_status_string(CAC_ERR_NULL_ARG);
    printf("cac %s (%d)\n", cac_version_string(), v);
    if (v / 10000 != CAC_VERSION_MAJOR || v / 100 % 100 < CAC_VERSION_MINOR) return 1;
    return s != NULL && s[0] != '\0' ? 0 : 1;
}
]=])
file(WRITE ${WORK_DIR}/plugin.c [=[
#include <cac/cac_loader.h>
#include <stdio.h>
int main(int argc, char **argv) {
    cac_api api;
    char err[256];
    if (argc < 2 || cac_api_load(&api, argv[1], err, sizeof err) != 0) {
        fprintf(stderr, "cac_api_load: %s\n", argc < 2 ? "no path" : err);
        return 1;
    }
    printf("loaded cac %s\n", api.version_string());
    cac_api_unload(&api);
    return 0;
}
]=])

# ---- pkg-config ----
if(PKG_CONFIG)
  set(ENV{PKG_CONFIG_PATH} "${libdir}/pkgconfig")
  run("pkg-config" ${PKG_CONFIG} --cflags --libs cac)
  separate_arguments(pc_flags UNIX_COMMAND "${run_output}")
  run("pkg-config --modversion" ${PKG_CONFIG} --modversion cac)
  string(STRIP "${run_output}" pc_version)
  if(NOT pc_version STREQUAL VERSION)
    message(FATAL_ERROR "cac.pc has version '${pc_version}', expected '${VERSION}'")
  endif()
  run("pkg-config consumer: compile" ${C_COMPILER} -std=c99 -Wall -Wextra -pedantic -Werror
      ${WORK_DIR}/direct.c ${pc_flags} -o ${WORK_DIR}/direct_pc)
  run("pkg-config consumer: run" ${WORK_DIR}/direct_pc)
else()
  message(STATUS "pkg-config not found: skipping the pkg-config consumer")
endif()

# ---- CMake package ----
file(WRITE ${WORK_DIR}/project/CMakeLists.txt [=[
cmake_minimum_required(VERSION 3.18)
project(cac_consumer LANGUAGES C)
find_package(cac 999 CONFIG QUIET)
if(cac_FOUND)
  message(FATAL_ERROR "find_package(cac 999) accepted version ${cac_VERSION}")
endif()
find_package(cac ${EXPECTED_VERSION} EXACT CONFIG REQUIRED)
add_executable(direct ../direct.c)
target_link_libraries(direct PRIVATE cac::cac)
add_executable(plugin ../plugin.c ${cac_LOADER_SOURCES})
set_target_properties(plugin PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_include_directories(plugin PRIVATE ${cac_INCLUDE_DIR})
target_link_libraries(plugin PRIVATE ${CMAKE_DL_LIBS})
]=])
set(generator_args)
if(GENERATOR)
  list(APPEND generator_args -G ${GENERATOR})
endif()
if(MAKE_PROGRAM)
  list(APPEND generator_args -DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM})
endif()
run("cmake consumer: configure" ${CMAKE_COMMAND} -S ${WORK_DIR}/project -B ${WORK_DIR}/build
    ${generator_args} -DCMAKE_C_COMPILER=${C_COMPILER} -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DEXPECTED_VERSION=${VERSION}
    -DCMAKE_BUILD_TYPE=Release)
run("cmake consumer: build" ${CMAKE_COMMAND} --build ${WORK_DIR}/build --config Release)
set(exe_dir ${WORK_DIR}/build)
if(EXISTS ${WORK_DIR}/build/Release/direct)
  set(exe_dir ${WORK_DIR}/build/Release)
endif()
run("cmake consumer: run cac::cac" ${exe_dir}/direct)
run("cmake consumer: run loader" ${exe_dir}/plugin ${libdir}/libcac.so.0)

file(REMOVE_RECURSE ${WORK_DIR})
