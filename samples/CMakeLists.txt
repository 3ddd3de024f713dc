# Sample programs that use libimpostor, and the procedural asset library they render.
add_subdirectory(assets)
add_subdirectory(common)       # what the renderers share: Embree scene, images, camera, threads
add_subdirectory(softshadows)  # soft shadows: impostor shafts against distributed ray tracing
add_subdirectory(lightcuts)    # lightcuts: impostor shafts for smooth clusters and tighter bounds
