# Producers and utilities: the baker library and the `pcso` command line.
find_package(OpenMesh REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

add_subdirectory(baker)
add_subdirectory(pcso)
