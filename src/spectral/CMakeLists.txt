add_library(cagemark_spectral STATIC
  laplacian.cpp canonical.cpp basis.cpp digest.cpp dense_solver.cpp sparse_solver.cpp)
target_link_libraries(cagemark_spectral PUBLIC cagemark_mesh Eigen3::Eigen PRIVATE Spectra::Spectra)
cagemark_warnings(cagemark_spectral)
