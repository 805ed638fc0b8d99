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
cagemark_test(test_gltf cagemark_cli cagemark_pipeline cagemark_formats)
# The Khronos glTF-Validator on every glTF the glTF tests write: test_gltf runs with
# CAGEMARK_GLTF_OUTPUTS set, then scripts/validate_gltf.sh (which installs the npm package
# gltf-validator into this build's validator/ folder on first use) must find 0 errors.
# Skipped (exit 77) where node/npm are missing.
if(TARGET test_gltf)
  add_test(NAME gltf_validator
           COMMAND sh -c "rm -rf \"$0\" && mkdir -p \"$0\" && { CAGEMARK_GLTF_OUTPUTS=\"$0\" \"$1\" > \"$0/test_gltf.log\" 2>&1 || { cat \"$0/test_gltf.log\"; exit 1; }; } && CAGEMARK_VALIDATOR_PREFIX=\"$2\" \"$3\" \"$0\""
                   ${CMAKE_CURRENT_BINARY_DIR}/gltf-outputs $<TARGET_FILE:test_gltf>
                   ${PROJECT_BINARY_DIR}/validator ${PROJECT_SOURCE_DIR}/scripts/validate_gltf.sh)
  set_tests_properties(gltf_validator PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
endif()
# Tools we did not write (issue 3): marked real assets re-compressed by glTF-Transform, gltfpack
# and Debian's draco_encoder/draco_decoder at 8-14 position bits, reordered, welded, deduplicated;
# `cagemark verify` must get every bit back; glTF-Transform's reader checks that only marked
# positions changed and seams stayed closed; the Khronos validator checks every glTF written.
# scripts/independent_tools.sh installs the pinned npm tools into this build's indep-tools/ on
# first use; skipped (77) without node/npm, draco_encoder or the shared data. Matrix:
# tests/independent-tools/matrix.tsv.
add_test(NAME independent_tools
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/independent_tools.sh $<TARGET_FILE:cagemark>
                 ${CMAKE_CURRENT_BINARY_DIR}/independent-tools)
set_tests_properties(independent_tools PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 3000
  ENVIRONMENT "CAGEMARK_SHARED_DATA=${CAGEMARK_SHARED_DATA};CAGEMARK_TOOLS_PREFIX=${PROJECT_BINARY_DIR}/indep-tools;CAGEMARK_VALIDATOR_PREFIX=${PROJECT_BINARY_DIR}/validator")
cagemark_test(test_sync cagemark_sync cagemark_pipeline cagemark_attacks)
# Independent subdividers (OpenMesh, tests/independent_subdiv.py) then `cagemark verify`.
cagemark_test(test_sync_independent cagemark_cli cagemark_attacks cagemark_formats OpenMeshCore OpenMeshTools)

# Hardening (issue 6): limits, the bad-input corpus, fuzz-finding replays, killed embeds, keys.
cagemark_test(test_limits cagemark_cli)
cagemark_test(test_bad_corpus cagemark_cli)
cagemark_test(test_fuzz_replay cagemark_formats cagemark_record)
cagemark_test(test_kill_embed cagemark_cli)
cagemark_test(test_security cagemark_cli)
if(TARGET test_fuzz_replay)
  target_compile_definitions(test_fuzz_replay PRIVATE CAGEMARK_FUZZ_REPLAY)
endif()
if(TARGET test_kill_embed)
  add_dependencies(test_kill_embed cagemark)  # runs the real executable and kills it
endif()
# libFuzzer targets (clang + CAGEMARK_SANITIZE; scripts/fuzz.sh). Hooked in here, not at the top.
option(CAGEMARK_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang and CAGEMARK_SANITIZE)" OFF)
if(CAGEMARK_FUZZ)
  add_subdirectory(${PROJECT_SOURCE_DIR}/fuzz ${PROJECT_BINARY_DIR}/fuzz)
endif()
cagemark_test(test_registry cagemark_registry cagemark_attacks cagemark_pipeline)
cagemark_test(test_bulk cagemark_cli cagemark_bulk cagemark_attacks)
cagemark_test(test_identify cagemark_pipeline cagemark_formats cagemark_attacks)
if(TARGET test_bulk)
  add_dependencies(test_bulk cagemark)  # the concurrency test runs two real processes
endif()
cagemark_test(test_report cagemark_cli cagemark_bulk)
