# Approximate symmetry group of a cage (near-isometric automorphisms), the group average of
# positions (the symmetrisation attack) and the group-invariant carriers of the spectral
# coefficients (the symmetry-aware mark).
add_library(cagemark_symmetry STATIC group.cpp invariant.cpp)
target_link_libraries(cagemark_symmetry PUBLIC cagemark_spectral cagemark_registration cagemark_core nlohmann_json::nlohmann_json)
cagemark_warnings(cagemark_symmetry)
