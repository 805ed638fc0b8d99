# Coarser suspects (levels of detail): a simplified copy resampled onto the reference cage.
add_library(cagemark_lod STATIC resample.cpp band_fill.cpp)
target_link_libraries(cagemark_lod PUBLIC cagemark_registration cagemark_metrics cagemark_mesh)
cagemark_warnings(cagemark_lod)
