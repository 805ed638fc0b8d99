# The public library: libcagemark.so, the C++ API of include/cagemark/ over the static libraries.
# Only cagemark::api is exported (api.map); every internal and third-party symbol stays local, so
# a consumer needs no other package than the system libraries this one loads.
add_library(cagemark_shared SHARED api.cpp)
add_library(cagemark::cagemark ALIAS cagemark_shared)
set_target_properties(cagemark_shared PROPERTIES
  OUTPUT_NAME cagemark
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  EXPORT_NAME cagemark
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/api.map)
target_include_directories(cagemark_shared PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(cagemark_shared PUBLIC cxx_std_17)
target_link_libraries(cagemark_shared PRIVATE cagemark_pipeline)
target_link_options(cagemark_shared PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/api.map"
                    "LINKER:--exclude-libs,ALL")
# Every symbol resolved at link time, except under the sanitizers and libFuzzer, whose runtimes
# a shared library takes from the executable that loads it.
if(NOT CAGEMARK_SANITIZE AND NOT CAGEMARK_FUZZ)
  target_link_options(cagemark_shared PRIVATE "LINKER:--no-undefined")
endif()
cagemark_warnings(cagemark_shared)
