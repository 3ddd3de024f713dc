# The `pcso` command line: one sub-command per file, registered in main.cpp.
add_executable(pcso
  main.cpp
  bake_command.cpp
  batch_command.cpp
  eval_command.cpp
  export_exr_command.cpp
  import_exr_command.cpp
  inspect_command.cpp
  query_command.cpp
  verify_command.cpp)
target_link_libraries(pcso PRIVATE pcso_baker pcso_batch pcso_exr pcso_eval pcso_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS pcso RUNTIME DESTINATION bin)
