# CGAL stays PRIVATE here: it adds -frounding-math, which no other target should get.
add_library(cagemark_metrics STATIC closest_point.cpp distortion.cpp)
target_link_libraries(cagemark_metrics PUBLIC cagemark_subdiv PRIVATE CGAL::CGAL TBB::tbb)
cagemark_warnings(cagemark_metrics)
