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
  pcso_add_test(test_baker SOURCES test_baker.cpp LIBS pcso_baker)
  pcso_add_test(test_bake_files SOURCES test_bake_files.cpp LIBS pcso_baker)
  target_compile_definitions(test_bake_files PRIVATE PCSO_BINARY="$<TARGET_FILE:pcso>")
  add_dependencies(test_bake_files pcso)
endif()

if(PCSO_BUILD_TOOLS)
  pcso_add_test(test_mesh_loading SOURCES test_mesh_loading.cpp LIBS pcso_mesh_io)
  pcso_add_test(test_mesh_loading_openmesh SOURCES test_mesh_loading_openmesh.cpp
                LIBS pcso_mesh_io OpenMeshCore)
  # OpenMesh's VectorT leaves its storage uninitialised by design; GCC flags the templates
  # instantiated here.
  target_compile_options(test_mesh_loading_openmesh PRIVATE -Wno-maybe-uninitialized)
  pcso_add_test(test_batch SOURCES test_batch.cpp LIBS pcso_batch)
  target_compile_definitions(test_batch PRIVATE PCSO_BINARY="$<TARGET_FILE:pcso>")
  add_dependencies(test_batch pcso)
  pcso_add_test(test_stability SOURCES test_stability.cpp LIBS pcso_eval)
  pcso_add_test(test_exr SOURCES test_exr.cpp LIBS pcso_exr pcso_baker)
  if(PCSO_BUILD_SAMPLES)  # the renderer libraries live in samples/softshadows, samples/lightcuts
    pcso_add_test(test_softshadows SOURCES test_softshadows.cpp LIBS pcso_softshadows)
    pcso_add_test(test_lightcuts SOURCES test_lightcuts.cpp LIBS pcso_lightcuts)
  endif()
endif()

# libimpostor: reader, validation, shafts, queries, scenes, threads, C++ wrapper (issue 3).
pcso_add_test(test_runtime_reader SOURCES test_runtime_reader.cpp LIBS impostor::impostor pcso_format)
# Scenes: the BVH against a scan of every instance, masks, skip_instance, the opacity cut,
# commit rules (the golden files' impostors as instances).
pcso_add_test(test_scene SOURCES test_scene.cpp LIBS impostor::impostor)
# libimpostor against the real baker (needs the tools).
if(TARGET pcso_baker)
  pcso_add_test(test_runtime_baked SOURCES test_runtime_baked.cpp LIBS impostor::impostor pcso_format pcso_baker)
endif()
# The kept fuzzer findings (tests/fuzz/regressions/), replayed through the harnesses' entry
# functions, which are compiled in here with any compiler (issue 6, docs/robustness.md).
if(PCSO_BUILD_TOOLS)
  pcso_add_test(test_fuzz_regressions
                SOURCES test_fuzz_regressions.cpp fuzz/fuzz_check.cpp fuzz/fuzz_pcso_reader.cpp
                        fuzz/fuzz_mesh_loaders.cpp fuzz/fuzz_exr_import.cpp
                LIBS pcso_exr pcso_baker pcso_format)
  # Resource limits end to end: peak memory of `pcso` children refusing absurd files, and of
  # bakes against the documented bound (issue 6, docs/robustness.md).
  pcso_add_test(test_resource_limits SOURCES test_resource_limits.cpp
                LIBS impostor::impostor pcso_format)
  target_compile_definitions(test_resource_limits PRIVATE PCSO_BINARY="$<TARGET_FILE:pcso>")
  add_dependencies(test_resource_limits pcso)
  # `pcso query` end to end: the real binary against the C API (issue 3).
  pcso_add_test(test_query_command SOURCES test_query_command.cpp LIBS pcso_baker)
  target_compile_definitions(test_query_command PRIVATE PCSO_BINARY="$<TARGET_FILE:pcso>")
  add_dependencies(test_query_command pcso)
endif()
