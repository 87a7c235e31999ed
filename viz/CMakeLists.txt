# drift::viz — the in-situ viewer (VTK off-screen rendering on rank 0). It reads
# the core through the Engine interface and is optional: a build without VTK
# builds and runs everything else. Until the viewer lands this target carries
# no sources.
add_library(drift_viz INTERFACE)
add_library(drift::viz ALIAS drift_viz)
target_link_libraries(drift_viz INTERFACE drift::core)
