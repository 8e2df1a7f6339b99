cmake_minimum_required(VERSION 3.18)
project(cac VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CAC_BUILD_TESTS "Build the test suite" ON)
option(CAC_BUILD_BENCH "Build the benchmarks" ON)
option(CAC_BUILD_EXAMPLES "Build the examples" ON)

include(GNUInstallDirs)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# The library links OpenBLAS's single-threaded build, found by path and pinned with a run
# path: a library must not start a BLAS thread pool in its host's process or depend on the
# host's BLAS thread settings. Parallelism is cac's own (the `threads` option).
set(CAC_OPENBLAS_DIR "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/openblas-serial"
    CACHE PATH "Folder of the serial OpenBLAS")
find_library(CAC_OPENBLAS openblas PATHS ${CAC_OPENBLAS_DIR} NO_DEFAULT_PATH REQUIRED)
find_path(CAC_CBLAS_INCLUDE cblas.h
          PATHS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE}/openblas-serial NO_DEFAULT_PATH
          REQUIRED)

set(CAC_WARNINGS -Wall -Wextra)

file(GLOB CAC_CORE_SOURCES CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/core/*.cpp ${PROJECT_SOURCE_DIR}/sim/*.cpp)
file(GLOB CAC_CAPI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/capi/*.cpp)

# Everything but the exported C layer, as a static library: the shared library is built from
# it, and the unit tests link it to reach internal functions.
add_library(cac_core STATIC ${CAC_CORE_SOURCES})
set_target_properties(cac_core PROPERTIES POSITION_INDEPENDENT_CODE ON
                      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(cac_core PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/include)
target_include_directories(cac_core SYSTEM PUBLIC ${CAC_CBLAS_INCLUDE})
target_compile_options(cac_core PRIVATE ${CAC_WARNINGS})
target_compile_definitions(cac_core PUBLIC EIGEN_NO_DEBUG EIGEN_DONT_PARALLELIZE)
target_link_libraries(cac_core PUBLIC Eigen3::Eigen ${CAC_OPENBLAS} Threads::Threads)

add_library(cac SHARED ${CAC_CAPI_SOURCES})
set_target_properties(cac PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                      BUILD_RPATH ${CAC_OPENBLAS_DIR} INSTALL_RPATH ${CAC_OPENBLAS_DIR})
target_compile_definitions(cac PRIVATE CAC_BUILDING_LIBRARY)
target_compile_options(cac PRIVATE ${CAC_WARNINGS})
target_include_directories(cac PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Only cac_* leaves the library: the version script hides the static C++ runtime pieces and
# anything else a dependency would export.
target_link_libraries(cac PRIVATE cac_core)
target_link_options(cac PRIVATE "-Wl,--version-script=${PROJECT_SOURCE_DIR}/capi/cac.map"
                    "-Wl,--no-undefined")
set_property(TARGET cac APPEND PROPERTY LINK_DEPENDS ${PROJECT_SOURCE_DIR}/capi/cac.map)

install(TARGETS cac EXPORT cacTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/cac DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

if(EXISTS ${PROJECT_SOURCE_DIR}/bindings-c/CMakeLists.txt)
  add_subdirectory(bindings-c)
endif()
if(CAC_BUILD_EXAMPLES AND EXISTS ${PROJECT_SOURCE_DIR}/examples/CMakeLists.txt)
  add_subdirectory(examples)
endif()
if(CAC_BUILD_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
if(CAC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
