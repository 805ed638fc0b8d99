add_library(cagemark_robustness STATIC bench.cpp svg.cpp draco_sweep.cpp draco_sweep_svg.cpp)
target_link_libraries(cagemark_robustness PUBLIC cagemark_pipeline cagemark_attacks PRIVATE TBB::tbb)
cagemark_warnings(cagemark_robustness)
