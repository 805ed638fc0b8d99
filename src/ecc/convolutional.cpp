#include "ecc/convolutional.h"

#include <limits>
#include <string>

#include "core/error.h"
#include "ecc/trellis.h"

namespace cagemark {

namespace {

// Degree of a GF(2) polynomial stored as bits (bit i = coefficient of x^i); -1 for zero.
int degree(std::uint32_t p) {
  int d = -1;
  while (p) {
    ++d;
    p >>= 1;
  }
  return d;
}

std::uint32_t gf2_mod(std::uint32_t a, std::uint32_t b) {
  const int db = degree(b);
  for (int da = degree(a); da >= db; da = degree(a)) a ^= b << (da - db);
  return a;
}

std::uint32_t gf2_gcd(std::uint32_t a, std::uint32_t b) {
  while (b) {
    const std::uint32_t r = gf2_mod(a, b);
    a = b;
    b = r;
  }
  return a;
}

std::string octal(std::uint32_t g) {
  std::string s;
  do {
    s.insert(s.begin(), static_cast<char>('0' + (g & 7u)));
    g >>= 3;
  } while (g);
  return s;
}

}  // namespace

Trellis::Trellis(const ConvCode& code)
    : K(code.constraint_length),
      n(code.generators.size()),
      states(1u << (code.constraint_length - 1)),
      output(std::size_t{1} << code.constraint_length, 0) {
  for (std::uint32_t reg = 0; reg < output.size(); ++reg) {
    std::uint32_t sym = 0;
    for (std::size_t j = 0; j < n; ++j) {
      // Code bit j is the mod-2 sum of the register cells that generator j taps.
      std::uint32_t taps = reg & code.generators[j], parity = 0;
      for (; taps; taps >>= 1) parity ^= taps & 1u;
      sym |= parity << j;
    }
    output[reg] = sym;
  }
}

ConvCode default_code(int rate_inverse) {
  ConvCode c;
  c.constraint_length = 3;
  c.terminate = true;
  if (rate_inverse == 2) {
    c.generators = {07, 05};
  } else if (rate_inverse == 3) {
    c.generators = {05, 07, 07};
  } else {
    throw UsageError("default_code: rate 1/" + std::to_string(rate_inverse) +
                     " has no default; use rate 1/2 or 1/3");
  }
  return c;
}

void validate(const ConvCode& code) {
  const int K = code.constraint_length;
  if (K < 2 || K > 9)
    throw UsageError("convolutional code: constraint length K=" + std::to_string(K) +
                     " is not supported; it must be 2..9");
  const std::size_t n = code.generators.size();
  if (n < 2 || n > 4)
    throw UsageError("convolutional code: " + std::to_string(n) +
                     " generators given; rate 1/n needs 2..4 of them");
  const std::uint32_t top = 1u << (K - 1);
  std::uint32_t any = 0;
  for (std::uint32_t g : code.generators) {
    if (g == 0 || g >= (1u << K))
      throw UsageError("convolutional code: generator " + octal(g) +
                       " (octal) must be non-zero "
                       "and fit in K=" +
                       std::to_string(K) + " bits (at most " + octal((1u << K) - 1) + ")");
    any |= g;
  }
  if (!(any & top))
    throw UsageError(
        "convolutional code: no generator taps the current input (bit K-1); "
        "use a smaller K or set the top bit of a generator");
  if (!(any & 1u))
    throw UsageError(
        "convolutional code: no generator taps the oldest register (bit 0); "
        "use a smaller K or set the low bit of a generator");
  // Massey–Sain: a rate 1/n code is non-catastrophic iff the gcd of its generator polynomials is
  // a power of D. Bit 0 is set in some generator, so that gcd cannot contain x here: it must be 1.
  std::uint32_t g = 0;
  for (std::uint32_t gi : code.generators) g = gf2_gcd(gi, g);
  if (g != 1)
    throw UsageError("convolutional code: the generators share the factor " + octal(g) +
                     " (octal) over GF(2), so the code is catastrophic; choose coprime generators");
}

std::size_t coded_length(const ConvCode& code, std::size_t k) {
  validate(code);
  const std::size_t tail =
      code.terminate ? static_cast<std::size_t>(code.constraint_length - 1) : 0;
  const std::size_t n = code.generators.size();
  const std::size_t max = std::numeric_limits<std::size_t>::max();
  if (k > max - tail || k + tail > max / n)
    throw UsageError("convolutional code: a message of " + std::to_string(k) +
                     " bits is too long to encode");
  return (k + tail) * n;
}

Bits conv_encode(const ConvCode& code, const Bits& message) {
  const std::size_t length = coded_length(code, message.size());
  const Trellis t(code);
  const std::size_t steps = length / t.n;
  Bits out;
  out.reserve(length);
  std::uint32_t state = 0;
  for (std::size_t i = 0; i < steps; ++i) {
    std::uint32_t u = 0;  // tail steps feed zeros
    if (i < message.size()) {
      if (message[i] > 1)
        throw UsageError("conv_encode: message bit " + std::to_string(i) + " is " +
                         std::to_string(message[i]) + "; bits must be 0 or 1");
      u = message[i];
    }
    const std::uint32_t reg = t.reg(state, u);
    const std::uint32_t sym = t.output[reg];
    for (std::size_t j = 0; j < t.n; ++j) out.push_back(static_cast<std::uint8_t>((sym >> j) & 1u));
    state = t.next(reg);
  }
  return out;
}

}  // namespace cagemark
