find_package(GTest REQUIRED)
include(GoogleTest)

# Under CAGEMARK_SANITIZE the test drivers are linked with the ASan/UBSan runtimes (malloc is
# ASan's, leaks are checked at exit) but not instrumented: the code under test is the libraries'
# and the tool's, which are; instrumenting the drivers (GoogleTest macros, test-local mesh
# builders) doubled their compile time for checks of test code only.
if(CAGEMARK_SANITIZE)
  set_property(DIRECTORY PROPERTY COMPILE_OPTIONS -fno-omit-frame-pointer)
  add_compile_definitions(CAGEMARK_TEST_SANITIZED=1)
endif()

# cagemark_test(<name> <libs...> [COST <c>] [LABEL quick|full] [PROPERTIES <p> <v>...]):
# tests/<name>.cpp -> executable <name>, discovered by ctest. Test data are read from
# CAGEMARK_TEST_DATA (tests/data, part of the repository; tests/test_env.h): a missing file fails.
# LABEL (default quick): `ctest -L quick` is the developer loop (under 3 minutes on 2 cores);
# an executable whose tests take more than a few seconds in all is `full`.
# COST orders a fresh build's run: ctest starts the costliest tests first (it has no timings of
# its own before the first run), so the long ones do not run alone at the end while the other
# cores idle; a value is roughly the Release seconds of the executable's longest tests (all the
# tests of one executable share it).
# Under the sanitizers every test runs slower than in Release (the synchronisation tests 10-16x),
# so their time limit is 5x there, and the long robustness loops run every 4th
# case (tests/case_subset.h; independent_tools: CAGEMARK_TEST_CASE_STRIDE).
if(CAGEMARK_SANITIZE)
  set(CAGEMARK_TEST_TIMEOUT 3000)
  set(CAGEMARK_TEST_CASE_STRIDE 4)
  set(CAGEMARK_CASE_TIMEOUT 900)
else()
  set(CAGEMARK_TEST_TIMEOUT 600)
  set(CAGEMARK_TEST_CASE_STRIDE 1)
  set(CAGEMARK_CASE_TIMEOUT 180)  # one independent_tools verify (the known misses synchronise long)
endif()
# CAGEMARK_TEST_LABELS: the labels whose tests are built and registered (the sanitizer stage of
# CI runs only the quick ones, so it builds only their executables).
set(CAGEMARK_TEST_LABELS "quick;full" CACHE STRING "Test labels to build and register (quick, full)")
function(cagemark_test name)
  cmake_parse_arguments(PARSE_ARGV 1 T "" "COST;LABEL" "PROPERTIES")
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
    return()
  endif()
  if(NOT T_COST)
    set(T_COST 0)
  endif()
  if(NOT T_LABEL)
    set(T_LABEL quick)
  endif()
  if(NOT T_LABEL IN_LIST CAGEMARK_TEST_LABELS)
    return()
  endif()
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${T_UNPARSED_ARGUMENTS} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    CAGEMARK_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
    CAGEMARK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CAGEMARK_BINARY_DIR="${PROJECT_BINARY_DIR}")
  target_compile_definitions(${name} PRIVATE CAGEMARK_TEST_CASE_STRIDE=${CAGEMARK_TEST_CASE_STRIDE})  # case_subset.h
  cagemark_warnings(${name})
  # The drivers' own code is light (the code under test is the libraries', built with the
  # configuration's flags): -O1 compiles them in two thirds of the time of -O3
  # (test_sync_independent.cpp: 15.8 s at -O3, 10.9 s at -O1).
  target_compile_options(${name} PRIVATE $<$<CONFIG:Release,RelWithDebInfo>:-O1>)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT ${CAGEMARK_TEST_TIMEOUT} COST ${T_COST} LABELS ${T_LABEL} ${T_PROPERTIES})
endfunction()

cagemark_test(test_core cagemark_core)
cagemark_test(test_mesh cagemark_mesh)
cagemark_test(test_ecc cagemark_ecc)
cagemark_test(test_spectral cagemark_spectral)
cagemark_test(test_formats cagemark_formats)
cagemark_test(test_subdiv cagemark_subdiv)
cagemark_test(test_metrics cagemark_metrics)
cagemark_test(test_registration COST 10 cagemark_registration)
cagemark_test(test_correspondence cagemark_registration)
cagemark_test(test_attacks cagemark_attacks)
cagemark_test(test_watermark cagemark_watermark cagemark_attacks)
cagemark_test(test_json cagemark_json cagemark_core)
cagemark_test(test_symmetry COST 20 LABEL full cagemark_watermark cagemark_attacks cagemark_formats)
cagemark_test(test_record cagemark_record)
cagemark_test(test_pipeline cagemark_pipeline cagemark_formats)
cagemark_test(test_cli cagemark_cli)
cagemark_test(test_api cagemark::cagemark)  # the public API through libcagemark.so only
cagemark_test(test_robustness COST 5 cagemark_robustness)
cagemark_test(test_usd cagemark_formats cagemark_pipeline)
cagemark_test(test_usd_crate cagemark_formats cagemark_cli)
# An independent USD reader (TinyUSDZ in headless Chromium, scripts/usd_independent.sh installs
# the npm package into this build's tinyusdz/ on first use) on every marked crate and USDZ, its
# USDA rendering read back and verified; repackaged and tessellated copies verified.
cagemark_test(test_usd_independent LABEL full COST 120 cagemark_cli cagemark_formats
              PROPERTIES ENVIRONMENT CAGEMARK_TINYUSDZ_PREFIX=${PROJECT_BINARY_DIR}/tinyusdz)
# The Khronos glTF-Validator on every glTF the glTF tests write: each test_gltf test keeps what
# it wrote in gltf-outputs/<test name>/ (CAGEMARK_GLTF_OUTPUTS), then `gltf_validator` runs
# scripts/validate_gltf.sh (which installs the npm package gltf-validator into this build's
# validator/ folder on first use) on the folder and must find 0 errors. Fixtures order them:
# `gltf_outputs_clean` empties the folder before any glTF test, `gltf_validator` runs after
# all of them (ctest -R gltf_validator runs them too). Skipped (exit 77) where node/npm are
# missing. (It used to run the whole of test_gltf a second time: 200 s more under the sanitizers.)
set(CAGEMARK_GLTF_OUTPUTS ${CMAKE_CURRENT_BINARY_DIR}/gltf-outputs)
cagemark_test(test_gltf cagemark_cli cagemark_pipeline cagemark_formats COST 30
              PROPERTIES ENVIRONMENT CAGEMARK_GLTF_OUTPUTS=${CAGEMARK_GLTF_OUTPUTS}
                         FIXTURES_REQUIRED gltf_outputs_clean FIXTURES_SETUP gltf_outputs)
# Multi-mesh scenes (per-mesh policy), --no-draco bounds, EXT_meshopt_compression files it builds
# with libmeshoptimizer; its outputs go to the validator too.
cagemark_test(test_gltf_scene cagemark_cli cagemark_pipeline cagemark_bulk cagemark_formats COST 20
              PROPERTIES ENVIRONMENT CAGEMARK_GLTF_OUTPUTS=${CAGEMARK_GLTF_OUTPUTS}
                         FIXTURES_REQUIRED gltf_outputs_clean FIXTURES_SETUP gltf_outputs)
if(TARGET test_gltf_scene)
  find_package(meshoptimizer REQUIRED)
  target_link_libraries(test_gltf_scene PRIVATE meshoptimizer::meshoptimizer)
endif()
if(TARGET test_gltf)
  add_test(NAME gltf_outputs_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${CAGEMARK_GLTF_OUTPUTS})
  set_tests_properties(gltf_outputs_clean PROPERTIES FIXTURES_SETUP gltf_outputs_clean LABELS quick)
  add_test(NAME gltf_validator
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/validate_gltf.sh ${CAGEMARK_GLTF_OUTPUTS})
  set_tests_properties(gltf_validator PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS quick
    FIXTURES_REQUIRED gltf_outputs ENVIRONMENT CAGEMARK_VALIDATOR_PREFIX=${PROJECT_BINARY_DIR}/validator)
endif()
# Tools we did not write: marked real assets re-compressed by glTF-Transform, gltfpack
# and Debian's draco_encoder/draco_decoder at 8-14 position bits, reordered, welded, deduplicated;
# `cagemark verify` must get every bit back; glTF-Transform's reader checks that only marked
# positions changed and seams stayed closed; the Khronos validator checks every glTF written.
# scripts/independent_tools.sh installs the pinned npm tools into this build's indep-tools/ on
# first use; skipped (77) without node/npm or draco_encoder outside CI, failed in CI. Matrix:
# tests/independent-tools/matrix.tsv.
# In the sanitizer build every 4th verify runs (CAGEMARK_TEST_CASE_STRIDE; every tool and
# refusal still runs): the test took 924 s there with all 125 verifies, 735 s with 37.
if("full" IN_LIST CAGEMARK_TEST_LABELS)
  add_test(NAME independent_tools
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/independent_tools.sh $<TARGET_FILE:cagemark>
                   ${CMAKE_CURRENT_BINARY_DIR}/independent-tools)
  set_tests_properties(independent_tools PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 3000 COST 400 LABELS full
    ENVIRONMENT "CAGEMARK_TEST_DATA=${PROJECT_SOURCE_DIR}/tests/data;CAGEMARK_TOOLS_PREFIX=${PROJECT_BINARY_DIR}/indep-tools;CAGEMARK_VALIDATOR_PREFIX=${PROJECT_BINARY_DIR}/validator;CAGEMARK_TEST_CASE_STRIDE=${CAGEMARK_TEST_CASE_STRIDE};CAGEMARK_CASE_TIMEOUT=${CAGEMARK_CASE_TIMEOUT}")
endif()
# docs/cli.md is generated from the tool's --help (scripts/cli_docs.sh): it must match the build.
add_test(NAME cli_docs COMMAND ${PROJECT_SOURCE_DIR}/scripts/cli_docs.sh --check $<TARGET_FILE:cagemark>)
set_tests_properties(cli_docs PROPERTIES LABELS quick)
cagemark_test(test_sync COST 60 LABEL full cagemark_sync cagemark_pipeline cagemark_attacks)
cagemark_test(test_sync_reject COST 10 LABEL full cagemark_sync cagemark_pipeline cagemark_attacks)
cagemark_test(test_curvature cagemark_sync)
cagemark_test(test_vertex_subset cagemark_sync)
cagemark_test(test_scene COST 20 LABEL full cagemark_pipeline cagemark_scene cagemark_attacks)
cagemark_test(test_lod COST 20 LABEL full cagemark_pipeline cagemark_lod cagemark_attacks cagemark_spectral)
# Levels of detail by meshoptimizer's own simplifier (libmeshoptimizer-dev) on real cages.
cagemark_test(test_lod_meshopt COST 40 LABEL full cagemark_pipeline cagemark_lod cagemark_attacks)
if(TARGET test_lod_meshopt)
  find_package(meshoptimizer REQUIRED)
  target_link_libraries(test_lod_meshopt PRIVATE meshoptimizer::meshoptimizer)
endif()
# Independent subdividers (OpenMesh, tests/independent_subdiv.py) then `cagemark verify`.
cagemark_test(test_sync_independent COST 100 LABEL full cagemark_cli cagemark_attacks cagemark_formats OpenMeshCore OpenMeshTools)

# Hardening: limits, the bad-input corpus, fuzz-finding replays, killed embeds, keys.
cagemark_test(test_limits cagemark_cli)
cagemark_test(test_bad_corpus COST 10 cagemark_cli)
cagemark_test(test_fuzz_replay cagemark_formats cagemark_record cagemark_registry cagemark_bulk)
cagemark_test(test_kill_embed cagemark_cli)
cagemark_test(test_security cagemark_cli)
cagemark_test(test_hardening cagemark_cli cagemark_bulk)
cagemark_test(test_walker cagemark_bulk)
if(TARGET test_walker)
  target_compile_definitions(test_walker PRIVATE CAGEMARK_FUZZ_REPLAY)  # findings throw
endif()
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
cagemark_test(test_bulk COST 10 cagemark_cli cagemark_bulk cagemark_attacks)
cagemark_test(test_identify cagemark_pipeline cagemark_formats cagemark_attacks)
cagemark_test(test_bulk_scale cagemark_bulk cagemark_formats cagemark_attacks)
cagemark_test(test_collusion cagemark_bulk cagemark_formats)
if(TARGET test_bulk)
  add_dependencies(test_bulk cagemark)  # the concurrency test runs two real processes
endif()
cagemark_test(test_report cagemark_cli cagemark_bulk)

# Evidence: RFC 3161 against a local test TSA, signed records, the registry's log, disputes.
cagemark_test(test_tsa cagemark_evidence OpenSSL::Crypto)
cagemark_test(test_evidence COST 20 cagemark_cli cagemark_registry OpenSSL::Crypto)
cagemark_test(test_dispute COST 30 cagemark_cli cagemark_dispute OpenSSL::Crypto)
