// The `pcso._pcso` extension module: libimpostor, the baker and the EXR tools for Python.
// The package `pcso` (pcso/__init__.py) re-exports everything; docs/python.md is the guide.
#include "bindings.h"

PYBIND11_MODULE(_pcso, m) {
  namespace pp = pcso::python;
  m.doc() =
      "pcso: bake, inspect and query prefiltered cross-section occluders (.pcso impostors) "
      "from Python and numpy.";
  m.attr("__version__") = PCSO_VERSION_STRING;
  pp::register_errors(m);
  pp::register_query_constants(m);
  pp::register_asset(m);
  pp::register_scene(m);
  pp::register_tools(m);
}
