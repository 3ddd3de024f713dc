# Sample programs that use libimpostor, and the procedural asset library they render.
add_subdirectory(assets)
add_subdirectory(softshadows)  # soft shadows: impostor shafts against distributed ray tracing
