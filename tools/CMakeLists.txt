# The CLI: a library (so tests run it in-process through run()) and a thin main. Each command
# family wires its flags in its own cli_*.cpp (CLI11, precompiled once for the target).
add_library(cagemark_cli STATIC cli.cpp cli_mark.cpp cli_attack.cpp cli_asset.cpp cli_bench.cpp
            cli_registry.cpp commands.cpp key.cpp bench_command.cpp
            bulk_embed_command.cpp bulk_verify_command.cpp registry_command.cpp scene_cli.cpp evidence_cli.cpp)
target_include_directories(cagemark_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cagemark_cli PUBLIC cagemark_pipeline cagemark_robustness cagemark_attacks cagemark_bulk cagemark_dispute
                      PRIVATE CLI11::CLI11)
target_precompile_headers(cagemark_cli PRIVATE <CLI/CLI.hpp>)
cagemark_warnings(cagemark_cli)

add_executable(cagemark main.cpp)
target_link_libraries(cagemark PRIVATE cagemark_cli)
cagemark_warnings(cagemark)
