cmake_minimum_required(VERSION 3.20)
project(cagemark VERSION 0.2.0 LANGUAGES CXX)
include(GNUInstallDirs)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)   # CGAL warns otherwise; benches need optimisation
endif()
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Every static library also goes into the shared public library (src/api): position-independent
# code throughout; no semantic interposition, so -fPIC keeps GCC's inlining of our functions.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-fno-semantic-interposition)
endif()

option(CAGEMARK_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CAGEMARK_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(CAGEMARK_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(CAGEMARK_WERROR "Treat compiler warnings on cagemark's own targets as errors (CI)" OFF)

# The sanitizers instrument the libraries, the tool and the fuzz targets; the test drivers are
# linked with their runtimes but compiled without them (tests/CMakeLists.txt).
set(CAGEMARK_SANITIZE_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
                            -fno-sanitize-recover=undefined)
if(CAGEMARK_SANITIZE)
  add_compile_options(${CAGEMARK_SANITIZE_FLAGS})
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- dependencies (all Debian packages; see scripts/install-deps.sh) ----
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(spectra REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(nanoflann REQUIRED)
find_package(CGAL REQUIRED)
find_package(OpenMesh REQUIRED CONFIG)   # CONFIG: CGAL ships a FindOpenMesh module that would shadow it; targets OpenMeshCore/OpenMeshTools
find_package(TBB REQUIRED)
# OpenSubdiv: Debian's OpenSubdivConfig.cmake is broken (references missing static libs): import by hand.
find_path(OSD_INCLUDE_DIR opensubdiv/version.h REQUIRED)
find_library(OSD_CPU_LIBRARY osdCPU REQUIRED)
add_library(OpenSubdiv::osdCPU SHARED IMPORTED)
set_target_properties(OpenSubdiv::osdCPU PROPERTIES IMPORTED_LOCATION "${OSD_CPU_LIBRARY}"
                      INTERFACE_INCLUDE_DIRECTORIES "${OSD_INCLUDE_DIR}")

# Warnings on our own targets only.
function(cagemark_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra
                         $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>  # GCC-only flag (clang warns)
                         $<$<BOOL:${CAGEMARK_WERROR}>:-Werror>)
endfunction()

add_subdirectory(src)
add_subdirectory(formats)
add_subdirectory(tools)
include(cmake/install.cmake)

if(CAGEMARK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CAGEMARK_BUILD_BENCH)
  add_subdirectory(bench)
endif()
