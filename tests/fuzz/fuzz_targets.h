// The fuzz harnesses' entry functions, one per parser. Each takes one input, runs it through
// the parser and everything downstream of it, checks the invariants that must hold for any
// input (no crash, no out-of-bounds access under ASan, no NaN where the API promises a number)
// and aborts with a message when one fails; a rejected input is not a failure.
//
// fuzz_main.cpp turns one of them into a libFuzzer target (LLVMFuzzerTestOneInput);
// tests/test_fuzz_regressions.cpp replays the kept inputs of tests/fuzz/regressions/ through
// all of them in the normal test suite.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pcso::fuzz {

// .pcso reader (libimpostor): open from memory with and without IMP_OPEN_VERIFY_PAYLOADS,
// as given and resealed (checksums recomputed so that mutations reach the field checks),
// introspect every plane and level, decode rows, sample, and run p2p / p2c / c2c, batch and
// scene queries.
int pcso_reader(const uint8_t* data, size_t size);

// Mesh loaders through pcso::load_mesh_from_memory; a mesh that loads is then baked at a tiny
// resolution and the .pcso it gives must pass libimpostor's full validation.
int mesh_obj(const uint8_t* data, size_t size);
int mesh_ply(const uint8_t* data, size_t size);
int mesh_off(const uint8_t* data, size_t size);
int mesh_stl(const uint8_t* data, size_t size);
int mesh_gltf(const uint8_t* data, size_t size);  // text .gltf, data-URI buffers only
int mesh_glb(const uint8_t* data, size_t size);

// EXR importer (pcso::pcso_from_exr): a .pcso it returns must pass libimpostor's validation.
int exr_import(const uint8_t* data, size_t size);

// Aborts with `what` when `ok` is false: the fuzzer then keeps the input as a crash.
void check(bool ok, const char* what);

// check()s that a .pcso image a parser produced (`what`: "baked", "imported") opens in
// libimpostor with IMP_OPEN_VERIFY_PAYLOADS, printing libimpostor's message if not.
void check_opens_verified(const std::vector<uint8_t>& bytes, const char* what);

}  // namespace pcso::fuzz
