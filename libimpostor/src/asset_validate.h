// Validation of an untrusted .pcso image, one function per concern (header, record regions,
// planes, levels, bake info, payloads), and its unpacking into imp_asset.
#pragma once

#include <cstdint>
#include <vector>

#include "asset.h"
#include "error.h"

namespace impostor::detail {

// imp_open_options resolved against the defaults, with the hard caps applied.
struct OpenLimits {
  uint32_t flags;
  uint32_t max_planes;
  uint32_t max_levels;
  uint32_t max_level_dimension;  // <= 2^24
  uint64_t max_file_size;
  uint64_t max_total_texels;
  uint32_t max_nodes;
  float unit_tolerance;
};

imp_result resolve_open_options(const imp_open_options* options, OpenLimits& limits,
                                ErrorSink& err);

// Validates asset.bytes[0, asset.size) completely and fills the rest of `asset`. Never reads
// outside the image, whatever it contains.
imp_result validate_and_unpack(imp_asset& asset, const OpenLimits& limits, ErrorSink& err);

// The polytope that bounds the mesh of node `node` (< nodes.size()) of the asset
// (imp_asset::node_bounds), computed on the first call (thread-safe; a call that throws, for
// memory, leaves it to the next).
const MeshBound& object_bound(const imp_asset& asset, uint32_t node);

// Payload checksums, texel ranges and zero padding (IMP_OPEN_VERIFY_PAYLOADS,
// imp_asset_verify_payloads).
imp_result verify_payloads(const imp_asset& asset, ErrorSink& err);

}  // namespace impostor::detail
