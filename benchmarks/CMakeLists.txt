# Speed figures (Google Benchmark), not tests: built with -DPCSO_BUILD_BENCHMARKS=ON and run
# by hand (docs/results.md, "Query speed", says how).
find_package(benchmark REQUIRED)

add_executable(pcso_query_benchmark query_benchmark.cpp)
# The baker bakes the timed assets at start-up; libimpostor is what is timed, against the
# samples' Embree scene of the same mesh.
if(NOT TARGET pcso_sample_common)
  message(FATAL_ERROR "PCSO_BUILD_BENCHMARKS needs PCSO_BUILD_SAMPLES (the Embree ray it times)")
endif()
target_link_libraries(pcso_query_benchmark PRIVATE
  impostor::impostor pcso_baker pcso_mesh_io pcso_sample_common benchmark::benchmark
  pcso_warnings)

# Shafts through forests of 1 to 10^6 instances against Embree instanced rays (a table, not
# Google Benchmark): the instanced Embree scene comes from samples/common, the random numbers
# (random.h) with pcso_eval's include directory.
add_executable(pcso_scene_benchmark scene_benchmark.cpp)
string(TOUPPER "${CMAKE_BUILD_TYPE}" pcso_build_type_upper)
target_link_libraries(pcso_scene_benchmark PRIVATE
  impostor::impostor pcso_sample_common pcso_baker pcso_mesh_io pcso_eval pcso_warnings)
target_compile_definitions(pcso_scene_benchmark PRIVATE
  PCSO_BUILD_DESCRIPTION="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}, flags '${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${pcso_build_type_upper}}'"
  PCSO_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

# The BC4 encoder on real bakes: elided blocks, libsquish against the exhaustive search, the
# error of each and the encode time (docs/results.md, "Compression").
add_executable(pcso_bc4_encode_stats bc4_encode_stats.cpp)
target_link_libraries(pcso_bc4_encode_stats PRIVATE
  impostor::impostor pcso_baker pcso_mesh_io pcso_warnings)

# The default bake's depth choice per mesh and its stability in the truth's rays and seed
# (docs/results.md, "Depth where the asset needs it").
add_executable(pcso_depth_choice_table depth_choice_table.cpp)
target_link_libraries(pcso_depth_choice_table PRIVATE pcso_eval pcso_baker pcso_mesh_io pcso_warnings)
