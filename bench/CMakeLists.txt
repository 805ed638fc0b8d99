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
