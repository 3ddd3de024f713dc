# shellcheck shell=bash
# The sample scene of test.sh and render-results.sh: the sample tree on a ground plane under a
# spherical area light. Sourced, not run.
#
#   prepare_tree BUILD WORKDIR      pcso-make-samples + obj_to_ply.py + pcso bake: writes
#                                   WORKDIR/tree.ply and WORKDIR/tree.pcso (once)
#   write_scene VARIANT SPP IMAGE [MODE [SAMPLER]] >WORKDIR/NAME.pbrt
#       VARIANT rays:     the tree casts shadows with ordinary shadow rays (the reference)
#               impostor: the tree's shadows come from tree.pcso ("string impostor")
#               none:     no tree (no occluder)
#               instanced: as impostor, the tree placed by ObjectBegin / ObjectInstance
#               shadowonly: no tree, only its impostor (Shape "impostor") casts the shadow
#       SPP     samples per pixel; IMAGE the output file (relative to the scene file)
#       MODE    the integrator's "impostorshadows": perlight (default) or persample
#       SAMPLER a pbrt-v3 sampler, default halton
# Renders are 160 x 120 with the directlighting integrator; the light takes 4 samples per
# shading point, so SPP samples per pixel are SPP shading points and 4 x SPP light samples
# (shadow rays, or with "perlight" impostor shadows one shaft per shading point).

prepare_tree() {
  local build=$1 work=$2
  local here
  here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
  mkdir -p "$work"
  if [ ! -f "$work/tree.pcso" ]; then
    "$build/samples/assets/pcso-make-samples" "$work/assets" >/dev/null
    python3 "$here/obj_to_ply.py" "$work/assets/tree.obj" "$work/tree.ply" >/dev/null
    "$build/tools/pcso/pcso" bake "$work/tree.ply" -o "$work/tree.pcso" >/dev/null
  fi
}

write_scene() {
  local variant=$1 spp=$2 image=$3 mode=${4:-perlight} sampler=${5:-halton}
  local tree
  case $variant in
    rays) tree='Shape "plymesh" "string filename" "tree.ply"' ;;
    impostor) tree='Shape "plymesh" "string filename" "tree.ply" "string impostor" "tree.pcso"' ;;
    none) tree='' ;;
    instanced)
      tree='ObjectBegin "tree"
    Shape "plymesh" "string filename" "tree.ply" "string impostor" "tree.pcso"
  ObjectEnd
  ObjectInstance "tree"'
      ;;
    shadowonly) tree='Shape "impostor" "string filename" "tree.pcso"' ;;
    *)
      echo "write_scene: unknown variant '$variant'" >&2
      return 1
      ;;
  esac
  cat <<EOF
LookAt 6 4.5 8   0.5 1.4 0   0 1 0
Camera "perspective" "float fov" [ 45 ]
Film "image" "integer xresolution" [ 160 ] "integer yresolution" [ 120 ]
  "string filename" [ "$image" ]
Sampler "$sampler" "integer pixelsamples" [ $spp ]
Integrator "directlighting" "string strategy" [ "all" ] "string impostorshadows" [ "$mode" ]
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 80 80 80 ] "integer nsamples" [ 4 ]
  Translate -7 9 -2
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Shape "sphere" "float radius" [ 1.5 ]
AttributeEnd
AttributeBegin
  Material "matte" "rgb Kd" [ 0.6 0.6 0.6 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
    "point P" [ -30 0 -30  30 0 -30  30 0 30  -30 0 30 ]
AttributeEnd
AttributeBegin
  Material "matte" "rgb Kd" [ 0.25 0.45 0.15 ]
  $tree
AttributeEnd
WorldEnd
EOF
}
