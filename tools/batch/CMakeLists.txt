# pcso_batch: baking whole asset libraries (`pcso batch`): discovery and manifests, sharding,
# incremental and crash-safe parallel baking, the report. docs/batch.md is the user's guide.
add_library(pcso_batch STATIC
  asset_list.cpp
  shard.cpp
  incremental.cpp
  batch.cpp
  batch_report.cpp)
target_include_directories(pcso_batch PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pcso_batch
  PUBLIC pcso_baker pcso_eval impostor::impostor nlohmann_json::nlohmann_json
  PRIVATE pcso_mesh_io pcso_warnings TBB::tbb)

# EXR output (--exr) comes from tools/exr when that library is part of the build; without it
# `pcso batch --exr` is refused as a usage error. tools/CMakeLists.txt adds this directory
# after tools/exr so that the target is known here.
if(TARGET pcso_exr)
  target_link_libraries(pcso_batch PRIVATE pcso_exr)
  target_compile_definitions(pcso_batch PRIVATE PCSO_BATCH_HAVE_EXR=1)
else()
  target_compile_definitions(pcso_batch PRIVATE PCSO_BATCH_HAVE_EXR=0)
endif()
