# Sample programs that use libimpostor, and the procedural asset library they render.
add_subdirectory(assets)
