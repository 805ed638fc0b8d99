# libFuzzer targets, one per reader. Built with -DCAGEMARK_FUZZ=ON (hooked in from
# tests/CMakeLists.txt), which needs clang and the sanitizer build:
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
#         -DCAGEMARK_SANITIZE=ON -DCAGEMARK_FUZZ=ON -DCAGEMARK_BUILD_BENCH=OFF
# scripts/fuzz.sh does that, makes the seed corpora and runs every target for a time budget.
# The same target bodies replay tests/corpus/fuzz/ in the ordinary test suite (test_fuzz_replay).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CAGEMARK_FUZZ needs clang (libFuzzer ships with it): configure with "
                      "-DCMAKE_CXX_COMPILER=clang++ (Debian: apt-get install clang libclang-rt-14-dev)")
endif()
if(NOT CAGEMARK_SANITIZE)
  message(FATAL_ERROR "CAGEMARK_FUZZ needs -DCAGEMARK_SANITIZE=ON: without ASan/UBSan the fuzzer "
                      "finds crashes only, not the memory errors that precede them")
endif()

# The harnesses are instrumented like the libraries (tests/, which adds this folder, is not).
add_compile_options(${CAGEMARK_SANITIZE_FLAGS})

# Coverage instrumentation for the code under test (libFuzzer's main comes with the targets).
foreach(lib cagemark_core cagemark_json cagemark_mesh cagemark_formats cagemark_ecc cagemark_record
            cagemark_registry cagemark_bulk)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()

# cagemark_fuzz(<name> <libs...>): fuzz/<name>.cpp -> executable <name> (in build-fuzz/fuzz/).
function(cagemark_fuzz name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  cagemark_warnings(${name})
endfunction()

cagemark_fuzz(fuzz_obj cagemark_formats)
cagemark_fuzz(fuzz_off cagemark_formats)
cagemark_fuzz(fuzz_ply cagemark_formats)
cagemark_fuzz(fuzz_gltf cagemark_formats)
cagemark_fuzz(fuzz_glb cagemark_formats)
cagemark_fuzz(fuzz_drc cagemark_formats)
cagemark_fuzz(fuzz_usda cagemark_formats)
cagemark_fuzz(fuzz_usdc cagemark_formats)
cagemark_fuzz(fuzz_usdz cagemark_formats)
cagemark_fuzz(fuzz_record cagemark_record)
cagemark_fuzz(fuzz_viterbi cagemark_ecc)
cagemark_fuzz(fuzz_registry cagemark_registry)
cagemark_fuzz(fuzz_walker cagemark_bulk)

add_custom_target(cagemark_fuzz_all DEPENDS fuzz_obj fuzz_off fuzz_ply fuzz_gltf fuzz_glb fuzz_drc
                                            fuzz_usda fuzz_usdc fuzz_usdz fuzz_record fuzz_viterbi
                                            fuzz_registry fuzz_walker)
