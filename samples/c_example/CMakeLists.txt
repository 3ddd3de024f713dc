# A standalone consumer of the installed libimpostor package: proof that a C renderer can
# find and link it. Not part of the main build; see build_and_run.sh.
cmake_minimum_required(VERSION 3.20)
project(impostor_c_example LANGUAGES C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

find_package(impostor REQUIRED)

add_executable(c_example main.c)
target_link_libraries(c_example PRIVATE impostor::impostor)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(c_example PRIVATE -Wall -Wextra -Wpedantic -Werror)
endif()
