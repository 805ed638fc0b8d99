# Google Benchmark programs (performance is measured here, never with timed test assertions).
# Debian's libbenchmark is a debug build: it prints a warning; only its own overhead is affected.
find_package(benchmark REQUIRED)

function(cagemark_bench name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} benchmark::benchmark)
  cagemark_warnings(${name})
endfunction()

cagemark_bench(bench_ecc cagemark_ecc)
cagemark_bench(bench_spectral cagemark_spectral)
cagemark_bench(bench_subdiv cagemark_subdiv cagemark_metrics)
cagemark_bench(bench_watermark cagemark_watermark)

# Empirical false-alarm rate of verify (a measurement program, not a Google Benchmark
# one): `false_alarm [--trials N]` writes results/false_alarm/*.csv (docs/threat-model.md).
add_executable(false_alarm false_alarm.cpp)
target_link_libraries(false_alarm PRIVATE cagemark_pipeline cagemark_formats cagemark_attacks)
target_compile_definitions(false_alarm PRIVATE CAGEMARK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
cagemark_warnings(false_alarm)

# Bulk verify throughput against registries of 1k/10k/100k records: one whole bulk run
# per measurement, so a plain program rather than a Google Benchmark (scripts/bench_bulk.sh).
add_executable(bench_bulk bench_bulk.cpp)
target_link_libraries(bench_bulk PRIVATE cagemark_bulk cagemark_attacks TBB::tbb)
target_compile_definitions(bench_bulk PRIVATE CAGEMARK_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
                           CAGEMARK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
cagemark_warnings(bench_bulk)
cagemark_bench(bench_sync cagemark_pipeline cagemark_attacks TBB::tbb)
