add_library(cagemark_registration STATIC
  transform.cpp
  point_index.cpp
  initial_pose.cpp
  icp.cpp
  icp_steps.cpp
  plane_icp.cpp
  face_map.cpp
  correspondence.cpp)
target_link_libraries(cagemark_registration
  PUBLIC cagemark_mesh
  PRIVATE nanoflann::nanoflann TBB::tbb)
cagemark_warnings(cagemark_registration)
