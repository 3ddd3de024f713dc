# The `pcso` command line: one sub-command per file, registered in main.cpp.
add_executable(pcso
  main.cpp
  bake_command.cpp)
target_link_libraries(pcso PRIVATE pcso_baker pcso_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS pcso RUNTIME DESTINATION bin)
