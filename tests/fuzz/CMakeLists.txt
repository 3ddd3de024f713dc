# libFuzzer harnesses (PCSO_BUILD_FUZZERS=ON, clang): one executable per parser, named
# fuzz_<target>, run by scripts/fuzz.sh with its seed corpus (make_seed_corpus.sh). The
# harness sources are also compiled into tests/test_fuzz_regressions, which replays the kept
# findings in regressions/ in the normal test suite, with any compiler.
add_library(pcso_fuzz_reader STATIC fuzz_check.cpp fuzz_pcso_reader.cpp)
target_link_libraries(pcso_fuzz_reader PUBLIC impostor::impostor PRIVATE pcso_format pcso_warnings)
add_library(pcso_fuzz_mesh STATIC fuzz_check.cpp fuzz_mesh_loaders.cpp)
target_link_libraries(pcso_fuzz_mesh PUBLIC pcso_baker PRIVATE pcso_warnings)
add_library(pcso_fuzz_exr STATIC fuzz_check.cpp fuzz_exr_import.cpp)
target_link_libraries(pcso_fuzz_exr PUBLIC pcso_exr PRIVATE pcso_warnings)

# fuzz_<target>: fuzz_main.cpp's LLVMFuzzerTestOneInput calls pcso::fuzz::<target>.
function(pcso_add_fuzzer target library)
  add_executable(fuzz_${target} fuzz_main.cpp)
  target_compile_definitions(fuzz_${target} PRIVATE PCSO_FUZZ_TARGET=${target})
  target_link_libraries(fuzz_${target} PRIVATE ${library} pcso_warnings)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endfunction()

pcso_add_fuzzer(pcso_reader pcso_fuzz_reader)
foreach(format obj ply off stl gltf glb)
  pcso_add_fuzzer(mesh_${format} pcso_fuzz_mesh)
endforeach()
pcso_add_fuzzer(exr_import pcso_fuzz_exr)
