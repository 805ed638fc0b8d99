add_library(cagemark_mesh STATIC cage.cpp half_edges.cpp manifold_split.cpp mesh.cpp profile.cpp)
target_link_libraries(cagemark_mesh PUBLIC cagemark_core Eigen3::Eigen)
cagemark_warnings(cagemark_mesh)
