# GoogleTest suites. Each suite is one executable; gtest_discover_tests makes every case a
# ctest test so that results are visible one by one.
find_package(GTest REQUIRED)
include(GoogleTest)

# Suites that read ../shared/testdata find it through PCSO_TESTDATA (see testdata.h).
set(PCSO_TESTDATA_DEFAULT "${PROJECT_SOURCE_DIR}/../shared/testdata")

function(pcso_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main pcso_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    PCSO_TESTDATA_DEFAULT="${PCSO_TESTDATA_DEFAULT}"
    PCSO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PCSO_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # Cases whose names contain "Thread" or "Concurrent" run work at once (threads, or processes
  # sharing files): they carry the label `concurrency` instead of `unit`, and the
  # ThreadSanitizer build runs them: ctest --test-dir build-tsan -L concurrency
  # (docs/robustness.md).
  set(concurrent "*Thread*:*Concurrent*")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${concurrent}"
                       PROPERTIES LABELS unit)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${concurrent}"
                       PROPERTIES LABELS concurrency)
endfunction()

# Runtime-only suites: they need libimpostor and nothing of the baker.
pcso_add_test(test_golden SOURCES test_golden.cpp LIBS impostor::impostor)

if(PCSO_BUILD_TOOLS)
  # Tests that run the real `pcso` binary do it through one helper (run_tool.h).
  add_library(pcso_test_tools STATIC run_tool.cpp)
  target_include_directories(pcso_test_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(pcso_test_tools PRIVATE GTest::gtest pcso_warnings)
  target_compile_definitions(pcso_test_tools PRIVATE PCSO_BINARY="$<TARGET_FILE:pcso>")
  add_dependencies(pcso_test_tools pcso)

  pcso_add_test(test_baker SOURCES test_baker.cpp LIBS pcso_baker)
  pcso_add_test(test_bake_files SOURCES test_bake_files.cpp LIBS pcso_baker pcso_test_tools)
  pcso_add_test(test_hier SOURCES test_hier.cpp LIBS pcso_baker impostor::impostor)
  pcso_add_test(test_small_stacks SOURCES test_small_stacks.cpp LIBS pcso_baker impostor::impostor)
  # The object-space bound behind turned instances' world boxes: the runtime's private
  # object_bound.cpp (no imp_ entry point exposes it) on baked meshes.
  pcso_add_test(test_object_bound
                SOURCES test_object_bound.cpp ${PROJECT_SOURCE_DIR}/libimpostor/src/object_bound.cpp
                LIBS pcso_baker pcso_format impostor::impostor)
  target_include_directories(test_object_bound PRIVATE ${PROJECT_SOURCE_DIR}/libimpostor/src)
endif()

if(PCSO_BUILD_TOOLS)
  pcso_add_test(test_mesh_loading SOURCES test_mesh_loading.cpp LIBS pcso_mesh_io)
  pcso_add_test(test_mesh_loading_openmesh SOURCES test_mesh_loading_openmesh.cpp
                LIBS pcso_mesh_io OpenMeshCore)
  # OpenMesh's VectorT leaves its storage uninitialised by design; GCC flags the templates
  # instantiated here.
  target_compile_options(test_mesh_loading_openmesh PRIVATE -Wno-maybe-uninitialized)
  pcso_add_test(test_batch SOURCES test_batch.cpp LIBS pcso_batch pcso_test_tools)
  pcso_add_test(test_depth_choice SOURCES test_depth_choice.cpp
                LIBS pcso_eval pcso_batch pcso_test_tools)
  pcso_add_test(test_stability SOURCES test_stability.cpp LIBS pcso_eval)
  pcso_add_test(test_exr SOURCES test_exr.cpp LIBS pcso_exr pcso_baker pcso_test_tools)
  if(PCSO_BUILD_SAMPLES)  # the renderer libraries live in samples/softshadows, samples/lightcuts
    pcso_add_test(test_softshadows SOURCES test_softshadows.cpp LIBS pcso_softshadows)
    pcso_add_test(test_lightcuts SOURCES test_lightcuts.cpp LIBS pcso_lightcuts)
  endif()
endif()

# libimpostor: reader, validation, shafts, queries, scenes, threads, C++ wrapper.
pcso_add_test(test_runtime_reader SOURCES test_runtime_reader.cpp LIBS impostor::impostor pcso_format)
# Scenes: the BVH against a scan of every instance, masks, skip_instance, the opacity cut,
# commit rules (the golden files' impostors as instances).
pcso_add_test(test_scene SOURCES test_scene.cpp LIBS impostor::impostor)
# Shaft constructors against the plain construction, and the ball-pair queries against the
# constructors and the batch calls, bit for bit (random and degenerate inputs).
pcso_add_test(test_shaft_spheres SOURCES test_shaft_spheres.cpp LIBS impostor::impostor)
# libimpostor against the real baker (needs the tools).
if(TARGET pcso_baker)
  pcso_add_test(test_runtime_baked SOURCES test_runtime_baked.cpp LIBS impostor::impostor pcso_format pcso_baker)
  # The predicted error of answers (sigma) against the plain queries.
  pcso_add_test(test_sigma SOURCES test_sigma.cpp LIBS impostor::impostor pcso_baker)
  # Format 2.0: trees written by the baker's serializer, read back, and corrupted field by field.
  pcso_add_test(test_format2 SOURCES test_format2.cpp LIBS impostor::impostor pcso_format pcso_baker)
endif()
# The kept fuzzer findings (tests/fuzz/regressions/), replayed through the harnesses' entry
# functions, which are compiled in here with any compiler (docs/robustness.md).
if(PCSO_BUILD_TOOLS)
  pcso_add_test(test_fuzz_regressions
                SOURCES test_fuzz_regressions.cpp fuzz/fuzz_check.cpp fuzz/fuzz_pcso_reader.cpp
                        fuzz/fuzz_mesh_loaders.cpp fuzz/fuzz_exr_import.cpp
                LIBS pcso_exr pcso_baker pcso_format)
  # Resource limits end to end: peak memory of `pcso` children refusing absurd files, and of
  # bakes against the documented bound (docs/robustness.md, "Limits" and "Memory").
  pcso_add_test(test_resource_limits SOURCES test_resource_limits.cpp
                LIBS impostor::impostor pcso_format pcso_test_tools)
  # BC4 levels: the runtime's block decoder (a private header) against libsquish, the
  # baker's encoder, baked assets, corrupt block maps, the command line.
  pcso_add_test(test_bc4 SOURCES test_bc4.cpp
                LIBS impostor::impostor pcso_format pcso_baker pcso_test_tools squish::squish)
  target_include_directories(test_bc4 PRIVATE ${PROJECT_SOURCE_DIR}/libimpostor/src)
  # `pcso query` end to end: the real binary against the C API.
  pcso_add_test(test_query_command SOURCES test_query_command.cpp LIBS pcso_baker pcso_test_tools)
  # README.md's `pcso bake` option table against `pcso bake --help` (the test skips when the
  # README is not at PCSO_README).
  pcso_add_test(test_readme_defaults SOURCES test_readme_defaults.cpp LIBS pcso_test_tools)
  target_compile_definitions(test_readme_defaults PRIVATE PCSO_README="${PROJECT_SOURCE_DIR}/README.md")
endif()

# tools/eval on hand-made data and a small generated mesh: metrics, equal-error speed-up,
# report and chart writers, the target-error search.
if(PCSO_BUILD_TOOLS)
  pcso_add_test(test_eval SOURCES test_eval.cpp LIBS pcso_eval)
  # Depth-aware sampling in libimpostor on a generated scene, and the depth channel of format
  # 2.2 against corruption.
  pcso_add_test(test_depth_sampling SOURCES test_depth_sampling.cpp LIBS pcso_eval)
  pcso_add_test(test_depth_format SOURCES test_depth_format.cpp LIBS pcso_baker)
endif()

# The Python module (tools/python) through pytest, with the build tree's package first on the
# path. Under AddressSanitizer the interpreter itself is not instrumented, so the sanitizer's
# runtime is preloaded, with libstdc++ (ASan resolves its exception interceptor at start-up,
# before the module would load libstdc++); LeakSanitizer is off: CPython keeps its
# allocations until exit by design.
if(TARGET pcso_python)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest"
                  RESULT_VARIABLE pcso_pytest_missing OUTPUT_QUIET ERROR_QUIET)
  if(pcso_pytest_missing)
    message(STATUS "pcso Python tests: no ctest entry, ${Python3_EXECUTABLE} has no pytest "
                   "(Debian: python3-pytest)")
  else()
    set(pcso_python_env "PYTHONPATH=${PROJECT_BINARY_DIR}/python")
    if(PCSO_SANITIZE STREQUAL "address")
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                      OUTPUT_VARIABLE pcso_asan_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so
                      OUTPUT_VARIABLE pcso_cxx_runtime OUTPUT_STRIP_TRAILING_WHITESPACE)
      list(APPEND pcso_python_env "LD_PRELOAD=${pcso_asan_runtime}:${pcso_cxx_runtime}"
           "ASAN_OPTIONS=detect_leaks=0")
    endif()
    add_test(NAME python.pcso
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                     ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(python.pcso PROPERTIES LABELS unit ENVIRONMENT "${pcso_python_env}")
  endif()
endif()
