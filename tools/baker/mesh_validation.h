// The validation pass every loaded mesh goes through before baking.
#pragma once

#include <string>

#include "mesh.h"

namespace pcso {

// Checks and cleans `mesh` in place; `file_name` starts every error message.
// - every triangle index is below the vertex count (InputError naming the triangle and index);
// - every position is finite (InputError naming the vertex and its coordinates);
// - zero-area triangles (a repeated index, or |cross(b - a, c - a)| == 0 in double) are
//   removed and counted in stats.degenerate_dropped;
// - vertices no triangle references are removed (noted in stats.warnings), so that bounds
//   computed from the positions are the bounds of the surface;
// - at least one triangle remains (InputError "no triangles" / "no triangles left" otherwise).
// Triangle order and winding are preserved.
void validate_mesh(Mesh& mesh, LoadStats& stats, const std::string& file_name);

}  // namespace pcso
