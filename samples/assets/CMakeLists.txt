# pcso-make-samples: writes the procedural sample asset library (see README.md). It depends on
# nothing but the standard library and nlohmann-json, so it builds even with PCSO_BUILD_TOOLS=OFF
# (where the top level does not look for nlohmann-json).
find_package(nlohmann_json REQUIRED)

add_executable(pcso-make-samples make_sample_assets.cpp)
target_link_libraries(pcso-make-samples PRIVATE nlohmann_json::nlohmann_json pcso_warnings)
