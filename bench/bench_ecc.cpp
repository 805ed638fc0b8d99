// Google Benchmark: soft Viterbi decoding of a 32-bit payload (the paper's k = 32) for the
// codes cagemark uses (bench/CMakeLists.txt builds it as bench_ecc).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "core/prf.h"
#include "ecc/convolutional.h"

namespace {

using namespace cagemark;

ConvCode bench_code(int K, int rate_inverse) {
  if (K == 3) return default_code(rate_inverse);
  ConvCode c;
  c.constraint_length = 7;
  c.generators = rate_inverse == 2 ? std::vector<std::uint32_t>{0171, 0133}
                                   : std::vector<std::uint32_t>{0133, 0171, 0165};
  return c;
}

// state.range(0) = K (3 or 7), state.range(1) = 1/rate (2 or 3).
void BM_ViterbiDecode32(benchmark::State& state) {
  const ConvCode code =
      bench_code(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const std::size_t k = 32;
  DetRng rng(42);
  Bits message(k);
  for (auto& b : message) b = static_cast<std::uint8_t>(rng.below(2));
  const Bits coded = conv_encode(code, message);
  std::vector<double> soft(coded.size());
  for (std::size_t j = 0; j < coded.size(); ++j)
    soft[j] = (coded[j] ? 1.0 : -1.0) + 0.7 * rng.normal();
  for (auto _ : state) benchmark::DoNotOptimize(viterbi_decode(code, soft, k));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(k));
}

BENCHMARK(BM_ViterbiDecode32)
    ->ArgNames({"K", "n"})
    ->Args({3, 2})
    ->Args({3, 3})
    ->Args({7, 2})
    ->Args({7, 3});

}  // namespace
BENCHMARK_MAIN();
