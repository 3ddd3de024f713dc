# The Python module (tools/python, docs/python.md): PCSO_BUILD_PYTHON defaults to ON when
# pybind11 and NumPy are found for the interpreter. That interpreter is Debian's
# /usr/bin/python3 when it exists (a python3 earlier on PATH, e.g. a pyenv shim, has neither
# Debian's numpy nor its pytest); pass -DPython3_EXECUTABLE=... to build for another one.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the pcso module is built for")
endif()

set(pcso_python_missing "")
if(NOT PCSO_BUILD_TOOLS)
  set(pcso_python_missing "PCSO_BUILD_TOOLS is off (the module binds the baker)")
elseif(PCSO_BUILD_FUZZERS)
  set(pcso_python_missing "a fuzzer build (PCSO_BUILD_FUZZERS) builds the harnesses only")
else()
  find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
  if(NOT Python3_FOUND)
    set(pcso_python_missing "no Python 3 with its headers and NumPy (Debian: python3-dev python3-numpy)")
  else()
    find_package(pybind11 CONFIG QUIET)
    if(NOT pybind11_FOUND)
      set(pcso_python_missing "pybind11 not found (Debian: pybind11-dev)")
    endif()
  endif()
endif()

if(pcso_python_missing STREQUAL "")
  option(PCSO_BUILD_PYTHON "Build the pcso Python module (pybind11, NumPy)" ON)
else()
  option(PCSO_BUILD_PYTHON "Build the pcso Python module (pybind11, NumPy)" OFF)
endif()

if(PCSO_BUILD_PYTHON AND NOT pcso_python_missing STREQUAL "")
  message(FATAL_ERROR "PCSO_BUILD_PYTHON is on but ${pcso_python_missing}")
elseif(PCSO_BUILD_PYTHON)
  message(STATUS "pcso Python module: on, for ${Python3_EXECUTABLE} (${Python3_VERSION}, "
                 "NumPy ${Python3_NumPy_VERSION}, pybind11 ${pybind11_VERSION})")
elseif(pcso_python_missing STREQUAL "")
  message(STATUS "pcso Python module: off (PCSO_BUILD_PYTHON=OFF)")
else()
  message(STATUS "pcso Python module: off: ${pcso_python_missing}")
endif()
