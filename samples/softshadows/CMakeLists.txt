# pcso-softshadows (issue 8): soft shadows of a mesh on a plane under a spherical light, by
# distributed ray tracing (Embree) and by impostor shafts (libimpostor). The renderer is a
# library (pcso_softshadows) so that tests render from memory; the executable adds the command
# line and the images. It bakes with the baker, so it needs the tools.
if(NOT TARGET pcso_baker)
  message(STATUS "samples/softshadows: skipped (needs PCSO_BUILD_TOOLS)")
  return()
endif()

find_package(embree 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenImageIO REQUIRED CONFIG)
find_package(Threads REQUIRED)
# The same workaround as tools/exr/CMakeLists.txt: Debian's OpenImageIO package lists
# /usr/include/opencv4 among its include directories even when OpenCV is not installed, and
# CMake refuses an imported target with a missing include directory.
foreach(target OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
  if(TARGET ${target})
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(dirs)
      set(existing "")
      foreach(dir IN LISTS dirs)
        if(IS_DIRECTORY "${dir}")
          list(APPEND existing "${dir}")
        endif()
      endforeach()
      set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${existing}")
    endif()
  endif()
endforeach()

# random.h (the evaluation's deterministic RNG) comes with pcso_eval's include directory.
add_library(pcso_softshadows STATIC ray_scene.cpp render.cpp)
target_include_directories(pcso_softshadows PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pcso_softshadows
  PUBLIC pcso_baker pcso_eval impostor::impostor
  PRIVATE embree Threads::Threads pcso_warnings)


add_executable(pcso-softshadows main.cpp image_output.cpp)
target_link_libraries(pcso-softshadows PRIVATE
  pcso_softshadows pcso_baker OpenImageIO::OpenImageIO CLI11::CLI11 pcso_warnings)
# Without --mesh the renderer runs the project's asset generator for the sample tree.
target_compile_definitions(pcso-softshadows PRIVATE
  PCSO_MAKE_SAMPLES_PATH="$<TARGET_FILE:pcso-make-samples>")
add_dependencies(pcso-softshadows pcso-make-samples)
