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
