find_package(GTest REQUIRED)
include(GoogleTest)

# cagemark_test(<name> <libs...>): tests/<name>.cpp -> executable <name>, discovered by ctest.
# Tests that need ../shared/data read CAGEMARK_SHARED_DATA and GTEST_SKIP() when it is absent.
function(cagemark_test name)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
    return()
  endif()
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    CAGEMARK_SHARED_DATA="${CAGEMARK_SHARED_DATA}"
    CAGEMARK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CAGEMARK_BINARY_DIR="${PROJECT_BINARY_DIR}")
  cagemark_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

cagemark_test(test_core cagemark_core)
cagemark_test(test_mesh cagemark_mesh)
cagemark_test(test_ecc cagemark_ecc)
cagemark_test(test_spectral cagemark_spectral)
cagemark_test(test_formats cagemark_formats)
cagemark_test(test_subdiv cagemark_subdiv)
cagemark_test(test_metrics cagemark_metrics)
cagemark_test(test_registration cagemark_registration)
cagemark_test(test_attacks cagemark_attacks)
cagemark_test(test_watermark cagemark_watermark cagemark_attacks)
cagemark_test(test_record cagemark_record)
cagemark_test(test_pipeline cagemark_pipeline cagemark_formats)
cagemark_test(test_cli cagemark_cli)
cagemark_test(test_robustness cagemark_robustness)
cagemark_test(test_usd cagemark_formats cagemark_pipeline)
