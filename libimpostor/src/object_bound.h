// A tighter object-space bound of an asset's mesh than its box, from what the file already
// holds: each plane's grid at the first level node 0 stores spans the silhouette along the
// plane's two in-plane axes (format/SPEC.md, "Levels"), so the mesh lies inside two slabs per
// plane and inside the box, a convex polytope (a k-DOP). Its vertices, computed once per asset (at
// its first scene instance), give a turned instance a world box nearer its mesh than the box of the
// 8 turned corners.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace impostor::detail {

using Point3d = std::array<double, 3>;

// The points x with lo <= dot(axis, x) <= hi.
struct Slab {
  Point3d axis;
  double lo, hi;
};

// What one plane's grid says of the mesh (a grid record's fields as stored): the two slabs
// along axis_u and axis_v, in object coordinates, for the plane through `center`. A level of
// blur radius r (format/SPEC.md: padded by r on every side) holds the silhouette r inside
// its edges. Each slab is widened by a pad far above the rounding of the baker's doubles to
// the file's floats (origin, texel size, axes, centre), so the slabs contain the mesh;
// `reach` (the box's diagonal) bounds how far a point of the mesh is from the centre.
void grid_slabs(const float center[3], const float axis_u[3], const float axis_v[3], float origin_u,
                float origin_v, float texel_size, uint32_t width, uint32_t height,
                float blur_radius, double reach, std::vector<Slab>& out);

// Half-spaces dot(n, x) <= offset (n of unit length, up to the file's rounding),
// structure-of-arrays and padded to a multiple of 4 with sides that hold every point, so that
// ball_in_sides tests four at a time with no tail.
struct HalfSpaces {
  std::vector<float> x, y, z, offset;
  size_t size() const { return x.size(); }
  bool empty() const { return x.empty(); }
};

// The box [lo, hi] cut by `slabs`, two ways:
// - vertices: a few points (each inside the box) whose hull contains every point of the box
//   that is inside every slab before its pad (the cut widened to a few fixed axes, so that
//   an instance has few points to carry into the world); rounding errors of the cut are many
//   orders below the slabs' pad;
// - sides: the slabs' sides that bound the cut itself (a side no vertex of the cut lies on
//   cuts nothing and is left out), deepest cut into the box first; with the box they are the
//   cut.
// Both are empty when the cut is degenerate: empty, flat, or with a side of the box under
// 1e-9 of its diagonal.
struct MeshBound {
  std::vector<Point3d> vertices;
  HalfSpaces sides;
};
MeshBound bound_mesh(const float lo[3], const float hi[3], const std::vector<Slab>& slabs);

// Does the ball of radius `grow` about p reach into every one of `sides` (p within `grow`
// of each half-space)? True for no sides.
bool ball_in_sides(const HalfSpaces& sides, const float p[3], float grow);

}  // namespace impostor::detail
