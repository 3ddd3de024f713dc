# pcso-softshadows: soft shadows of a mesh on a plane under a spherical light, by
# distributed ray tracing (Embree) and by impostor shafts (libimpostor). The renderer is a
# library (pcso_softshadows) so that tests render from memory; the executable adds the command
# line and the images. It bakes with the baker, so it needs the tools. The Embree scene, the
# image output and the work sharing are in samples/common (pcso_sample_common).
if(NOT TARGET pcso_sample_common)
  message(STATUS "samples/softshadows: skipped (needs PCSO_BUILD_TOOLS)")
  return()
endif()

find_package(CLI11 REQUIRED)

# random.h (the evaluation's deterministic RNG) comes with pcso_eval's include directory.
add_library(pcso_softshadows STATIC render.cpp)
target_include_directories(pcso_softshadows PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pcso_softshadows
  PUBLIC pcso_sample_common pcso_baker pcso_eval impostor::impostor
  PRIVATE pcso_warnings)

add_executable(pcso-softshadows main.cpp)
target_link_libraries(pcso-softshadows PRIVATE
  pcso_softshadows pcso_baker CLI11::CLI11 pcso_warnings)
