add_library(cagemark_attacks STATIC geometric.cpp reorder.cpp tessellate.cpp remesh.cpp registry.cpp)
# tessellate/remesh: OpenSubdiv through cagemark_subdiv, OpenMesh for simplification and remeshing,
# closest points (cagemark_metrics) to project remeshed vertices back onto the input surface.
target_link_libraries(cagemark_attacks PUBLIC cagemark_registration cagemark_subdiv
                      PRIVATE cagemark_metrics OpenMeshCore OpenMeshTools)
cagemark_warnings(cagemark_attacks)
