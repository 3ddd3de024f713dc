# pcso_eval: accuracy against ray-traced ground truth (docs/results.md, "How we measure").
# Embree casts the exact rays; the impostor side goes through libimpostor's public C API only,
# exactly as a renderer would call it. Used by `pcso eval` and the stability tests.
add_library(pcso_eval STATIC
  ground_truth.cpp
  query_sets.cpp
  metrics.cpp
  chart.cpp
  evaluation.cpp
  report.cpp
  config_search.cpp
  depth_choice.cpp)
target_include_directories(pcso_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pcso_eval
  PUBLIC pcso_baker impostor::impostor nlohmann_json::nlohmann_json
  PRIVATE embree TBB::tbb pcso_warnings)
