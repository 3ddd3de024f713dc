# Producers and utilities: the baker library and the `pcso` command line.
find_package(OpenMesh REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(embree 3 REQUIRED)  # exact ground truth for `pcso eval` (tools/eval)

add_subdirectory(baker)
add_subdirectory(eval)
add_subdirectory(exr)  # EXR export/import, contact sheets, verify (pcso_exr)
add_subdirectory(batch)  # batch baking of asset libraries (pcso_batch); after exr, for --exr
add_subdirectory(pcso)
if(PCSO_BUILD_PYTHON)
  add_subdirectory(python)  # the `pcso` Python module (cmake/PcsoPython.cmake decides)
endif()
