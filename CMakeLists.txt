cmake_minimum_required(VERSION 3.25)
# C is enabled because Cyclone DDS's idlc generates C sources (transport/).
project(cdkf VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(CDKF_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CDKF_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# libFuzzer targets (fuzz/, scripts/fuzz.sh; clang only). With any compiler, fuzz/ adds replay
# tests of its seed and regression inputs to the test suite (ctest -L fuzz).
option(CDKF_FUZZ "Build the libFuzzer targets with ASan + UBSan (clang only)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
# clang checks the locking annotations of core/include/cdkf/mutex.h (GUARDED_BY, REQUIRES, ...);
# a finding fails the build (CI's clang build is scripts/fuzz.sh's).
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_compile_options(-Wthread-safety -Werror=thread-safety)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# The Python package cdkf (python/: pybind11 over the client's library), for Debian's interpreter
# (the python3 first on PATH may be another one). Built when pybind11 is found; its module is a
# shared object that links the static libraries, so they are compiled position-independent.
option(CDKF_BUILD_PYTHON "Build the Python package cdkf (python/, pybind11)" ON)
set(CDKF_PYTHON /usr/bin/python3 CACHE FILEPATH "The Python interpreter of the cdkf package")
if(CDKF_BUILD_PYTHON)
  set(PYBIND11_FINDPYTHON ON)
  set(Python_EXECUTABLE ${CDKF_PYTHON})
  find_package(pybind11 2.10 CONFIG QUIET)
  if(pybind11_FOUND)
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  else()
    message(STATUS "pybind11 not found (apt-get install pybind11-dev python3-dev): the Python "
                   "package cdkf is not built")
    set(CDKF_BUILD_PYTHON OFF)
  endif()
endif()

# The version header (cdkf/version.h: kVersion, kCommit, kBuild) for the programs that report it.
include(cmake/BuildCommit.cmake)
cdkf_build_commit(CDKF_COMMIT)
message(STATUS "cdkf ${PROJECT_VERSION}, commit ${CDKF_COMMIT}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in ${PROJECT_BINARY_DIR}/generated/cdkf/version.h
               @ONLY)
add_library(cdkf_version INTERFACE)
target_include_directories(cdkf_version INTERFACE ${PROJECT_BINARY_DIR}/generated)

# Before the folders: training/ registers its tests with ctest itself (they were built but never
# run while enable_testing() came after it).
if(CDKF_BUILD_TESTS)
  enable_testing()
endif()
add_subdirectory(core)
add_subdirectory(dataset)
add_subdirectory(storage)
add_subdirectory(transport)
if(TARGET cdkf_transport)
  add_subdirectory(protocol)
endif()
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(training)
if(CDKF_BUILD_PYTHON AND TARGET cdkf_client_lib AND EXISTS ${PROJECT_SOURCE_DIR}/python/CMakeLists.txt)
  add_subdirectory(python)
endif()
# Support code of the tests and benchmarks (support/): child processes, /proc readers, the
# server wired in process. With the DDS transport only, as the service benchmark.
if((CDKF_BUILD_TESTS OR CDKF_BUILD_BENCHMARKS) AND TARGET cdkf_transport)
  add_subdirectory(support)
endif()

if(CDKF_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(CDKF_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
# The fuzz targets' corpus replays are tests; the libFuzzer binaries need CDKF_FUZZ. An image's
# build (tests off) needs neither, nor the folder.
if(CDKF_BUILD_TESTS OR CDKF_FUZZ)
  add_subdirectory(fuzz)
endif()

# `cmake --install build --prefix DIR` (the Docker image's layout): the two programs, the shipped
# models and configurations, and the Cyclone DDS loopback configuration.
if(TARGET cdkf AND TARGET cdkf-server)
  install(TARGETS cdkf cdkf-server RUNTIME DESTINATION bin)
endif()
install(DIRECTORY models/ DESTINATION share/cdkf/models)
install(DIRECTORY configs/ DESTINATION share/cdkf/configs)
install(FILES transport/cyclonedds-loopback.xml DESTINATION share/cdkf)
