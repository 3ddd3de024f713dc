# pcso_find_openimageio(): find_package(OpenImageIO) with a fix for Debian's package, which
# lists /usr/include/opencv4 among its include directories even when OpenCV is not installed;
# CMake refuses an imported target with a missing include directory, so only the directories
# that exist are kept. A macro, so that the imported targets land in the caller's directory.
macro(pcso_find_openimageio)
  find_package(OpenImageIO REQUIRED CONFIG)
  foreach(_pcso_oiio_target OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
    if(TARGET ${_pcso_oiio_target})
      get_target_property(_pcso_oiio_dirs ${_pcso_oiio_target} INTERFACE_INCLUDE_DIRECTORIES)
      if(_pcso_oiio_dirs)
        set(_pcso_oiio_existing "")
        foreach(_pcso_oiio_dir IN LISTS _pcso_oiio_dirs)
          if(IS_DIRECTORY "${_pcso_oiio_dir}")
            list(APPEND _pcso_oiio_existing "${_pcso_oiio_dir}")
          endif()
        endforeach()
        set_target_properties(${_pcso_oiio_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
                                                              "${_pcso_oiio_existing}")
      endif()
    endif()
  endforeach()
endmacro()
