#pragma once
/// \file fuzz_viterbi.h
/// Body of the Viterbi target (fuzz_viterbi.cpp; replayed by tests/test_fuzz_replay.cpp).
// The convolutional code's decoders (ecc/convolutional.h), driven by a code
// description and a received word taken from the input. Layout: byte 0 constraint length K
// (any value: invalid codes must be refused), byte 1 number of generators, 2 bytes per
// generator, 1 byte termination flag, 1 byte message length k, then the received values
// (8 bytes each: raw doubles, so NaN, Inf and denormals all occur). Invariants on every valid
// code: the decoders accept exactly coded_length values, a clean code word decodes to its
// message (both soft and hard), and a decoded message has k bits of 0/1.
#include <cstring>
#include <vector>

#include "ecc/convolutional.h"
#include "fuzz/fuzz_common.h"

namespace cagemark::fuzz {

/// Takes bytes from the front of the input; zeros once it is used up.
struct ByteReader {
  const std::uint8_t* p;
  std::size_t n;
  std::uint8_t byte() {
    if (n == 0) return 0;
    --n;
    return *p++;
  }
};

/// One input: a code and a received word.
inline void fuzz_viterbi(const std::uint8_t* data, std::size_t size) {
  init();
  ByteReader in{data, size};
  ConvCode code;
  code.constraint_length = in.byte() % 12;  // 0..11: outside 2..9 must be refused
  code.generators.clear();
  const int ng = in.byte() % 6;  // 0..5: outside 2..4 must be refused
  for (int i = 0; i < ng; ++i) {
    const std::uint32_t hi = in.byte(), lo = in.byte();
    code.generators.push_back((hi << 8) | lo);
  }
  code.terminate = in.byte() & 1;
  const std::size_t k = in.byte() % 80;  // 0..79 (the pipeline uses 1..64)
  std::vector<double> soft;
  while (in.n >= 8) {
    double v;
    std::memcpy(&v, in.p, 8);
    in.p += 8;
    in.n -= 8;
    soft.push_back(v);
  }

  guarded([&] {
    const Bits decoded = viterbi_decode(code, soft, k);
    require(decoded.size() == k, "soft decoder returns k bits");
    for (auto b : decoded) require(b <= 1, "decoded bits are 0 or 1");
  });
  guarded([&] {
    Bits hard(soft.size());
    for (std::size_t i = 0; i < soft.size(); ++i) hard[i] = soft[i] > 0 ? 1 : 0;
    const Bits decoded = viterbi_decode_hard(code, hard, k);
    require(decoded.size() == k, "hard decoder returns k bits");
  });
  guarded([&] {
    // A clean code word of a message made from the received values decodes to that message.
    Bits message(k);
    for (std::size_t i = 0; i < k; ++i) message[i] = i < soft.size() && soft[i] > 0 ? 1 : 0;
    const Bits word = conv_encode(code, message);
    require(word.size() == coded_length(code, k), "encoder length");
    std::vector<double> clean(word.size());
    for (std::size_t i = 0; i < word.size(); ++i) clean[i] = word[i] ? 1.0 : -1.0;
    require(viterbi_decode(code, clean, k) == message, "clean soft code word decodes");
    require(viterbi_decode_hard(code, word, k) == message, "clean hard code word decodes");
  });
}

}  // namespace cagemark::fuzz
