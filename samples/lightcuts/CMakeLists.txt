# pcso-lightcuts: a lightcuts renderer (Walter et al. 2005) whose point-to-cluster
# visibility can come from impostor shafts (smooth and bound modes, the paper's section IV.A).
# The renderer is a library (pcso_lightcuts) so that tests render from memory; the executable
# adds the command line, the scenes' assets and the images. Embree scene, image output and
# work sharing come from samples/common.
if(NOT TARGET pcso_sample_common)
  message(STATUS "samples/lightcuts: skipped (needs PCSO_BUILD_TOOLS)")
  return()
endif()

find_package(CLI11 REQUIRED)

# random.h (the evaluation's deterministic RNG) comes with pcso_eval's include directory.
add_library(pcso_lightcuts STATIC lights.cpp light_tree.cpp lightcuts_scene.cpp lightcuts.cpp
                                  scenes.cpp)
target_include_directories(pcso_lightcuts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pcso_lightcuts
  PUBLIC pcso_sample_common pcso_baker pcso_mesh_io pcso_eval impostor::impostor
  PRIVATE pcso_warnings)

add_executable(pcso-lightcuts main.cpp)
target_link_libraries(pcso-lightcuts PRIVATE pcso_lightcuts CLI11::CLI11 pcso_warnings)
