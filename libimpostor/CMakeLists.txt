# libimpostor: the runtime. The C++ standard library and the OS only.
#
# Built as a shared library by default: a renderer (C or C++) links one small library and
# includes one C header, and only the imp_ symbols are exported (hidden visibility). A C
# program can link it with the C linker because libstdc++ is libimpostor's own dependency.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(IMPOSTOR_BUILD_SHARED "Build libimpostor as a shared library" ON)
if(IMPOSTOR_BUILD_SHARED)
  set(impostor_library_type SHARED)
else()
  set(impostor_library_type STATIC)
endif()

add_library(impostor ${impostor_library_type}
  src/asset_open.cpp
  src/asset_validate.cpp
  src/asset_info.cpp
  src/bvh.cpp
  src/checksum.cpp
  src/coherent_order.cpp
  src/object_bound.cpp
  src/platform_posix.cpp
  src/query.cpp
  src/query_lanes.cpp
  src/result.cpp
  src/scene.cpp
  src/shaft.cpp)
add_library(impostor::impostor ALIAS impostor)
target_include_directories(impostor
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The format header and the warning flags are build-time only: users of impostor.h need
# neither, so they stay out of the exported interface.
target_link_libraries(impostor PRIVATE $<BUILD_INTERFACE:pcso_format> $<BUILD_INTERFACE:pcso_warnings>)
target_compile_definitions(impostor PRIVATE IMP_BUILDING_LIBRARY)
if(IMPOSTOR_BUILD_SHARED)
  target_compile_definitions(impostor INTERFACE IMP_SHARED)
endif()
set_target_properties(impostor PROPERTIES
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME impostor)

# ---- install: headers, library, CMake package (impostor::impostor), pkg-config ----
install(TARGETS impostor EXPORT impostorTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES include/impostor/impostor.h include/impostor/impostor.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/impostor)
# The on-disk structs, for third-party writers and tools; impostor.h does not include it.
install(FILES ${PROJECT_SOURCE_DIR}/format/pcso_format.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/impostor)

set(impostor_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/impostor)
install(EXPORT impostorTargets NAMESPACE impostor:: DESTINATION ${impostor_cmake_dir})
configure_package_config_file(cmake/impostorConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/impostorConfig.cmake
  INSTALL_DESTINATION ${impostor_cmake_dir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/impostorConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES
  ${CMAKE_CURRENT_BINARY_DIR}/impostorConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/impostorConfigVersion.cmake
  DESTINATION ${impostor_cmake_dir})

# pkg-config: paths relative to the .pc file, so `cmake --install --prefix P` is relocatable.
set(impostor_pc_dir ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
  set(IMPOSTOR_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
else()
  file(RELATIVE_PATH impostor_pc_up "/root/${impostor_pc_dir}" "/root")
  string(REGEX REPLACE "/$" "" impostor_pc_up "${impostor_pc_up}")
  set(IMPOSTOR_PC_PREFIX "\${pcfiledir}/${impostor_pc_up}")
endif()
if(IMPOSTOR_BUILD_SHARED)
  set(IMPOSTOR_PC_LIBS_PRIVATE "")
else()
  set(IMPOSTOR_PC_LIBS_PRIVATE "-lstdc++ -lm")
endif()
configure_file(cmake/impostor.pc.in ${CMAKE_CURRENT_BINARY_DIR}/impostor.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/impostor.pc DESTINATION ${impostor_pc_dir})
