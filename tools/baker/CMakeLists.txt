# The baker: mesh loading and validation, plane layout, coverage rasterization, the blur
# pyramid, encodings and the atomic .pcso writer. Used by the `pcso` command and the tests.
add_library(pcso_baker STATIC
  planes.cpp
  coverage_rasterizer.cpp
  pyramid.cpp
  triangle_tree.cpp
  texel_encoding.cpp
  bc4_encoder.cpp
  pcso_writer.cpp
  atomic_file.cpp
  bake.cpp)
target_include_directories(pcso_baker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pcso_baker
  PUBLIC pcso_format pcso_mesh_io impostor::impostor
  PRIVATE pcso_warnings TBB::tbb squish::squish)
target_compile_definitions(pcso_baker PUBLIC PCSO_VERSION_STRING="${PROJECT_VERSION}")

# Mesh loaders live in their own library so that the heavy tinygltf header is compiled once,
# in the file that needs it. OBJ, PLY, OFF and STL have parsers of our own (safe on untrusted
# sizes, line-numbered errors); tests compare them against OpenMesh's readers.
add_library(pcso_mesh_io STATIC
  mesh_loader.cpp
  mesh_validation.cpp
  obj_reader.cpp
  ply_reader.cpp
  off_reader.cpp
  stl_reader.cpp
  gltf_reader.cpp
  text_scan.cpp)
target_include_directories(pcso_mesh_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pcso_mesh_io
  PUBLIC impostor::impostor
  PRIVATE pcso_warnings TinyGLTF::TinyGLTF)
