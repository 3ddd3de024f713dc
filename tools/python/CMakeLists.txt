# The Python module `pcso` (docs/python.md): a pybind11 extension `pcso._pcso` over libimpostor,
# the baker and the EXR tools, plus the package's pure-Python files and type stubs. Built into
# ${PROJECT_BINARY_DIR}/python/pcso so that `PYTHONPATH=build/python python3 -c "import pcso"`
# works from the build tree; installed into the interpreter's platlib under the prefix.
# The caller (tools/CMakeLists.txt) has found Python3 (Interpreter, Development.Module, NumPy)
# and pybind11.
include(GNUInstallDirs)

set(pcso_python_dir ${PROJECT_BINARY_DIR}/python/pcso)

pybind11_add_module(pcso_python MODULE
  module.cpp
  errors.cpp
  asset_binding.cpp
  query_binding.cpp
  scene_binding.cpp
  tools_binding.cpp)
target_link_libraries(pcso_python PRIVATE
  impostor::impostor pcso_baker pcso_eval pcso_exr TBB::tbb Python3::NumPy pcso_warnings)
set_target_properties(pcso_python PROPERTIES
  OUTPUT_NAME _pcso
  LIBRARY_OUTPUT_DIRECTORY ${pcso_python_dir})

# The package's own files, copied beside the extension whenever they change.
set(pcso_python_files __init__.py __init__.pyi _pcso.pyi py.typed)
set(pcso_python_copies "")
foreach(f IN LISTS pcso_python_files)
  add_custom_command(OUTPUT ${pcso_python_dir}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/pcso/${f}
            ${pcso_python_dir}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pcso/${f})
  list(APPEND pcso_python_copies ${pcso_python_dir}/${f})
endforeach()
add_custom_target(pcso_python_files ALL DEPENDS ${pcso_python_copies})
add_dependencies(pcso_python pcso_python_files)

# Where the package goes, relative to the install prefix: the interpreter's platlib relative
# to its data directory (Debian: lib/python3.11/dist-packages, so the default prefix /usr/local
# is where Debian's python3 looks; a venv: lib/python3.X/site-packages).
execute_process(
  COMMAND ${Python3_EXECUTABLE} -c
    "import os, sysconfig; print(os.path.relpath(sysconfig.get_path('platlib'), sysconfig.get_path('data')))"
  OUTPUT_VARIABLE pcso_python_platlib OUTPUT_STRIP_TRAILING_WHITESPACE)
set(PCSO_PYTHON_INSTALL_DIR "${pcso_python_platlib}" CACHE STRING
    "Where `cmake --install` puts the pcso Python package, relative to the prefix")
file(RELATIVE_PATH pcso_python_to_lib "/root/${PCSO_PYTHON_INSTALL_DIR}/pcso"
     "/root/${CMAKE_INSTALL_LIBDIR}")
set_target_properties(pcso_python PROPERTIES INSTALL_RPATH "$ORIGIN/${pcso_python_to_lib}")
install(TARGETS pcso_python LIBRARY DESTINATION ${PCSO_PYTHON_INSTALL_DIR}/pcso)
list(TRANSFORM pcso_python_files PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/pcso/)
install(FILES ${pcso_python_files} DESTINATION ${PCSO_PYTHON_INSTALL_DIR}/pcso)
