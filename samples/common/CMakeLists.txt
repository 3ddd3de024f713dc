# pcso_sample_common: what the sample renderers share: the Embree scene of a mesh and a ground
# quad (ray_scene.h), image output through OpenImageIO (image_output.h), a pinhole camera,
# sampling maps and work sharing (header-only). The samples bake with the baker and use its
# Vec3 and Mesh, so this needs the tools.
if(NOT TARGET pcso_baker)
  message(STATUS "samples/common: skipped (needs PCSO_BUILD_TOOLS)")
  return()
endif()

find_package(embree 3 REQUIRED)
find_package(Threads REQUIRED)
pcso_find_openimageio()  # cmake/PcsoOpenImageIO.cmake

add_library(pcso_sample_common STATIC ray_scene.cpp image_output.cpp placement.cpp
                                      sample_assets.cpp)
target_include_directories(pcso_sample_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# atomic_file.h (atomic image writes) and vec3.h / mesh.h come with the baker.
target_link_libraries(pcso_sample_common
  PUBLIC pcso_baker Threads::Threads
  PRIVATE embree OpenImageIO::OpenImageIO pcso_warnings)
# sample_assets.cpp runs the project's asset generator.
target_compile_definitions(pcso_sample_common PRIVATE
  PCSO_MAKE_SAMPLES_PATH="$<TARGET_FILE:pcso-make-samples>")
add_dependencies(pcso_sample_common pcso-make-samples)
