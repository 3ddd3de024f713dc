# Producers and utilities: the baker library and the `pcso` command line.
find_package(OpenMesh REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
# libsquish (Debian libsquish-dev, no CMake package): the BC4 block encoder of the baker.
# Debian's libsquish.pc says includedir=/include, so the paths are looked up with its
# answers as hints only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(squish_pc REQUIRED libsquish)
find_path(SQUISH_INCLUDE_DIR squish.h HINTS ${squish_pc_INCLUDE_DIRS} REQUIRED)
find_library(SQUISH_LIBRARY squish HINTS ${squish_pc_LIBRARY_DIRS} REQUIRED)
add_library(squish::squish UNKNOWN IMPORTED GLOBAL)  # the tests decode with it too
set_target_properties(squish::squish PROPERTIES IMPORTED_LOCATION "${SQUISH_LIBRARY}"
                      INTERFACE_INCLUDE_DIRECTORIES "${SQUISH_INCLUDE_DIR}")
find_package(embree 3 REQUIRED)  # exact ground truth for `pcso eval` (tools/eval)

add_subdirectory(baker)
add_subdirectory(eval)
add_subdirectory(exr)  # EXR export/import, contact sheets, verify (pcso_exr)
add_subdirectory(batch)  # batch baking of asset libraries (pcso_batch); after exr, for --exr
add_subdirectory(pcso)
if(PCSO_BUILD_PYTHON)
  add_subdirectory(python)  # the `pcso` Python module (cmake/PcsoPython.cmake decides)
endif()
