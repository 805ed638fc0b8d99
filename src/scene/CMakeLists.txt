# Scene-level correspondence: the connected pieces of a suspect scene, indexed by signature, and
# the pieces that stand for each reference cage (merged, split, instanced, re-parented meshes).
add_library(cagemark_scene STATIC parts.cpp scene_parts.cpp assemble.cpp)
target_link_libraries(cagemark_scene PUBLIC cagemark_registry cagemark_registration cagemark_mesh)
cagemark_warnings(cagemark_scene)
