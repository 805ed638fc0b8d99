# The only module that includes OpenSubdiv: it stays PRIVATE so no other target sees its headers.
add_library(cagemark_subdiv STATIC osd_refiner.cpp weight_rows.cpp subdivide.cpp refine_positions.cpp stencil_table.cpp)
target_link_libraries(cagemark_subdiv PUBLIC cagemark_mesh PRIVATE OpenSubdiv::osdCPU)
cagemark_warnings(cagemark_subdiv)
