// An order for a batch of shafts in which shafts that start near each other come one after
// another, so that a scene query walks the same nodes and instance records while they are
// still in the caches. Every shaft's answer is its own whatever the order; only the time
// changes.
#pragma once

#include <cstdint>
#include <vector>

#include "impostor/impostor.h"

namespace impostor::detail {

// The indices 0 .. count - 1 of `shafts`, sorted by the Morton code (10 bits an axis) of
// each origin's cell in the box [lo, hi] (origins outside it clamped onto it; a flat or
// empty axis gives every origin cell 0 on it); equal codes stay in index order. O(count),
// three passes of a radix sort. Throws std::bad_alloc.
std::vector<uint32_t> morton_order(const imp_shaft* shafts, uint32_t count, const float lo[3],
                                   const float hi[3]);

}  // namespace impostor::detail
