# Synchronisation (paper Sec. 3.4): register a dense suspect, detect its subdivision level, fit
# the reference cage to it. CGAL stays behind cagemark_metrics' TriangleIndex.
add_library(cagemark_sync STATIC surface.cpp curvature.cpp sampling.cpp cage_solver.cpp fit.cpp level.cpp vertex_match.cpp
            vertex_subset.cpp pose_search.cpp families.cpp order_step.cpp match_step.cpp surface_step.cpp synchronise.cpp
            unmarked.cpp)
target_link_libraries(cagemark_sync PUBLIC cagemark_subdiv cagemark_metrics cagemark_registration nlohmann_json::nlohmann_json
                      PRIVATE TBB::tbb)
cagemark_warnings(cagemark_sync)
# The fit's sparse factorisation (Eigen's SimplicialLDLT, instantiated here) spends most of its
# time in one short inner loop whose speed swung by 20 % with where unrelated changes put it.
# Loops aligned to 64 bytes in this file only: the moved bishop's fit 1.55 -> 1.47 s, the CLI's
# moved rook and bishop 3 % faster; the same bytes out.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" OR CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set_source_files_properties(cage_solver.cpp PROPERTIES COMPILE_OPTIONS "-falign-loops=64")
endif()
