add_library(cagemark_watermark STATIC plan.cpp codec.cpp detection.cpp mark.cpp)
target_link_libraries(cagemark_watermark PUBLIC cagemark_spectral cagemark_ecc cagemark_mesh)
cagemark_warnings(cagemark_watermark)
