#pragma once
/// \file trellis.h
/// Internal to cagemark_ecc: the shift-register tables shared by the encoder and the decoder.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ecc/convolutional.h"

namespace cagemark {

/// Tables of a validated code. A register value `reg` holds U_n in bit K-1 and the state
/// (U_{n-1} .. U_{n-K+1}) in bits K-2..0; output[reg] packs the n code bits, generator j in bit j.
struct Trellis {
  explicit Trellis(const ConvCode& code);

  std::uint32_t reg(std::uint32_t state, std::uint32_t u) const { return (u << (K - 1)) | state; }
  static std::uint32_t next(std::uint32_t reg) { return reg >> 1; }

  int K;                              ///< constraint length
  std::size_t n;                      ///< code bits per input bit
  std::uint32_t states;               ///< 2^(K-1)
  std::vector<std::uint32_t> output;  ///< 2^K entries
};

}  // namespace cagemark
