cmake_minimum_required(VERSION 3.20)
project(pcso VERSION 0.1.0 DESCRIPTION "Prefiltered cross-section occluders" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(PcsoOpenImageIO)

option(PCSO_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(PCSO_BUILD_TOOLS "Build the baker and the pcso command line" ON)
option(PCSO_BUILD_TESTS "Build the GoogleTest suites" ON)
option(PCSO_BUILD_SAMPLES "Build the sample renderers" ON)
option(PCSO_BUILD_BENCHMARKS "Build the Google Benchmark programs" OFF)
option(PCSO_BUILD_FUZZERS "Build the libFuzzer harnesses (needs clang)" OFF)
set(PCSO_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address' (ASan+UBSan) or 'thread'")
include(PcsoPython)  # PCSO_BUILD_PYTHON: on when pybind11 and NumPy are found

# Warnings for our own targets only; third-party headers come in as SYSTEM.
add_library(pcso_warnings INTERFACE)
target_compile_options(pcso_warnings INTERFACE
  $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>
  $<$<COMPILE_LANG_AND_ID:C,GNU,Clang>:-Wall -Wextra -Wpedantic>
  $<$<BOOL:${PCSO_WERROR}>:-Werror>)

if(PCSO_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(PCSO_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT PCSO_SANITIZE STREQUAL "")
  message(FATAL_ERROR "PCSO_SANITIZE must be empty, 'address' or 'thread', not '${PCSO_SANITIZE}'")
endif()

# Fuzzers (tests/fuzz, scripts/fuzz.sh): libFuzzer ships with clang only. Everything is built
# with its coverage instrumentation; only the harness executables link libFuzzer's main.
if(PCSO_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PCSO_BUILD_FUZZERS needs clang (libFuzzer), not "
                        "${CMAKE_CXX_COMPILER_ID}: configure with CC=clang CXX=clang++")
  endif()
  if(NOT PCSO_BUILD_TOOLS)
    message(FATAL_ERROR "PCSO_BUILD_FUZZERS needs PCSO_BUILD_TOOLS (the mesh loaders, the EXR importer)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# The .pcso contract: a header-only POD target shared by producers and readers.
add_library(pcso_format INTERFACE)
target_include_directories(pcso_format INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/format>
  $<INSTALL_INTERFACE:include/impostor>)

add_subdirectory(libimpostor)
if(PCSO_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(PCSO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PCSO_BUILD_SAMPLES)
  add_subdirectory(samples)
endif()
if(PCSO_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(PCSO_BUILD_BENCHMARKS)
  # The benchmarks bake their assets with the baker, so they need the tools.
  if(NOT PCSO_BUILD_TOOLS)
    message(FATAL_ERROR "PCSO_BUILD_BENCHMARKS needs PCSO_BUILD_TOOLS")
  endif()
  add_subdirectory(benchmarks)
endif()
