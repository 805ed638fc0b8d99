# Synchronisation (paper Sec. 3.4): register a dense suspect, detect its subdivision level, fit
# the reference cage to it. CGAL stays behind cagemark_metrics' TriangleIndex.
add_library(cagemark_sync STATIC surface.cpp curvature.cpp sampling.cpp cage_solver.cpp fit.cpp level.cpp vertex_match.cpp pose_search.cpp synchronise.cpp)
target_link_libraries(cagemark_sync PUBLIC cagemark_subdiv cagemark_metrics cagemark_registration nlohmann_json::nlohmann_json
                      PRIVATE TBB::tbb)
cagemark_warnings(cagemark_sync)
