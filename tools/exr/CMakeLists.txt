# pcso_exr: the inspection and interchange views of .pcso assets. Multi-part EXR export and
# import (OpenEXR), contact sheets (OpenImageIO) and asset verification. Their headers are
# free of OpenEXR and OpenImageIO: only the .cpp files here include them.
find_package(OpenEXR 3 REQUIRED CONFIG)
pcso_find_openimageio()  # cmake/PcsoOpenImageIO.cmake

# The contact sheet is a module opened on first use (contact_sheet_loader.cpp): Debian's
# OpenImageIO loads some 260 shared libraries, which every `pcso` command would otherwise pay
# for at start-up.
include(GNUInstallDirs)
add_library(pcso_contact_sheet MODULE contact_sheet.cpp)
target_link_libraries(pcso_contact_sheet
  PRIVATE pcso_baker impostor::impostor pcso_warnings OpenImageIO::OpenImageIO)
set_target_properties(pcso_contact_sheet PROPERTIES
  PREFIX "lib" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
install(TARGETS pcso_contact_sheet LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/pcso)

add_library(pcso_exr STATIC
  exr_export.cpp
  exr_import.cpp
  contact_sheet_loader.cpp
  asset_verify.cpp)
target_include_directories(pcso_exr PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# OpenEXR is public so that tests can read and craft EXR files with OpenEXR's own API; the
# headers of pcso_exr do not include it.
target_link_libraries(pcso_exr
  PUBLIC pcso_baker impostor::impostor OpenEXR::OpenEXR
  PRIVATE pcso_warnings ${CMAKE_DL_LIBS})
target_compile_definitions(pcso_exr PRIVATE
  PCSO_CONTACT_SHEET_BUILD_PATH="$<TARGET_FILE:pcso_contact_sheet>"
  PCSO_CONTACT_SHEET_FILE_NAME="$<TARGET_FILE_NAME:pcso_contact_sheet>"
  PCSO_CONTACT_SHEET_INSTALL_PATH="${CMAKE_INSTALL_LIBDIR}/pcso/$<TARGET_FILE_NAME:pcso_contact_sheet>")
add_dependencies(pcso_exr pcso_contact_sheet)  # whoever builds pcso_exr gets the module too
