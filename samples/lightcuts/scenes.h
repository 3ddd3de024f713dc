// The sample's scenes, in the spirit of the paper's (section V.A), built procedurally:
//   airwar     many instances of one small aeroplane over a ground plane (Air War);
//   colonnade  a box closed but for one side, which is lined with columns, with an object
//              inside (Colonnade): the heavily occluded scene;
//   forest     a ring of trees around a central object (Forest).
// Every object is one mesh baked once and instanced (lightcuts_scene.h). The forest and the
// colonnade's central object use the project's sample assets (samples/assets: tree.obj,
// blob.gltf), loaded from `assets_dir`; the rest are built here.
#pragma once

#include <string>
#include <vector>

#include "lightcuts_scene.h"

namespace pcso::lightcuts {

// A closed box mesh (12 triangles, outward), as a validated LoadedMesh named `name`.
LoadedMesh box_mesh(const std::string& name, Vec3 lo, Vec3 hi);
// A closed prism of `sides` sides around the y axis, radius `r`, from y = 0 to y = height.
LoadedMesh column_mesh(const std::string& name, double r, double height, int sides);
// An aeroplane of boxes (fuselage, wings, tailplane, fin), nose along +x, about 2 units long.
LoadedMesh aeroplane_mesh();

const std::vector<std::string>& scene_names();
// Throws std::invalid_argument for an unknown name, InputError for a bad asset file.
SceneDescription make_scene(const std::string& name, const std::string& assets_dir);

SceneDescription make_airwar_scene(int aeroplanes = 80);
// The colonnade's building (back, left and right walls and the roof): one mesh baked as a
// hierarchical impostor, one face a leaf (the default), or two convex slabs (a wall and the
// roof) in four instances, each its own impostor ("colonnade-slabs").
enum class ColonnadeBuilding { hierarchical, slabs };
SceneDescription make_colonnade_scene(const std::string& assets_dir,
                                      ColonnadeBuilding building = ColonnadeBuilding::hierarchical);
SceneDescription make_forest_scene(const std::string& assets_dir);

// The tests' tiny scene: a square roof (a convex slab, side `roof_size`, at `roof_height`)
// on the ground under the default sky; the camera looks down at it from the side, so the
// image holds open ground, the roof and the shade beneath it.
SceneDescription make_shelter_scene(double roof_size = 3.0, double roof_height = 0.6);

}  // namespace pcso::lightcuts
