// Byte-level codecs of the crate format (see crate_bytes.h). Written from the format's
// description: LZ4 framing as USD's TfFastCompression lays it out, integer coding as its
// integerCoding describes it; every length is checked before it is trusted.
#include "formats/usd/crate_bytes.h"

#include <lz4.h>

#include <algorithm>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "core/limits.h"

namespace cagemark::usd::crate {

namespace {

constexpr std::size_t kMaxChunks = 127;             // the chunk count is a signed byte
constexpr std::size_t kLz4ChunkBytes = 0x7E000000;  // LZ4_MAX_INPUT_SIZE: USD's chunk size
constexpr std::size_t kLz4MaxRatio = 255;           // LZ4 cannot expand a block more than this

template <class T>
T load(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);  // the format and every supported host are little-endian
  return v;
}

/// Working space needed to hold the coded form of `count` integers of `width` bytes.
std::size_t coded_size(std::size_t count, std::size_t width) {
  return count ? width + (count * 2 + 7) / 8 + count * width : 0;
}

/// Decompresses into at most `capacity` bytes; returns the decoded length.
std::size_t lz4_into(std::string_view in, char* out, std::size_t capacity, const Cursor& where,
                     const char* what) {
  if (in.empty()) where.fail(std::string(what) + ": an empty compressed block");
  const std::size_t chunks = static_cast<unsigned char>(in[0]);
  in.remove_prefix(1);
  if (chunks > kMaxChunks)
    where.fail(std::string(what) + ": " + std::to_string(chunks) +
               " compressed chunks; USD writes at most 127");
  const auto block = [&](std::string_view src, char* dst, std::size_t cap) {
    if (src.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      where.fail(std::string(what) + ": a compressed block larger than LZ4 allows");
    const int n = LZ4_decompress_safe(src.data(), dst, static_cast<int>(src.size()),
                                      static_cast<int>(std::min(cap, kLz4ChunkBytes)));
    if (n < 0)
      where.fail(std::string(what) + ": corrupt LZ4 data (or it decodes to more than declared)");
    return static_cast<std::size_t>(n);
  };
  if (chunks == 0) return block(in, out, capacity);
  std::size_t done = 0;
  for (std::size_t k = 0; k < chunks; ++k) {
    if (in.size() < 4) where.fail(std::string(what) + ": a compressed chunk header is cut short");
    const std::int32_t n = load<std::int32_t>(in.data());
    in.remove_prefix(4);
    if (n < 0 || static_cast<std::size_t>(n) > in.size())
      where.fail(std::string(what) + ": compressed chunk " + std::to_string(k) + " claims " +
                 std::to_string(n) + " bytes; " + std::to_string(in.size()) + " are left");
    done += block(in.substr(0, static_cast<std::size_t>(n)), out + done, capacity - done);
    in.remove_prefix(static_cast<std::size_t>(n));
  }
  return done;
}

template <class Int, class Small, class Medium>
std::vector<Int> decode_ints(std::string_view compressed, std::size_t count, const Cursor& where,
                             const char* what) {
  using SInt = typename std::make_signed<Int>::type;
  if (count == 0) return {};
  check_buffer_limit(where.label() + ": " + what, count * sizeof(Int));
  // Never allocate more than the compressed bytes can decode to.
  const std::size_t bound = compressed.size() * kLz4MaxRatio + 64;
  const std::size_t cap = std::min(coded_size(count, sizeof(Int)), bound);
  if (cap < sizeof(Int) + (count * 2 + 7) / 8)
    where.fail(std::string(what) + ": " + std::to_string(count) + " integers cannot come from " +
               std::to_string(compressed.size()) + " compressed bytes");
  std::string work(cap, '\0');
  const std::size_t n = lz4_into(compressed, work.data(), work.size(), where, what);
  const std::size_t codes_bytes = (count * 2 + 7) / 8;
  if (n < sizeof(Int) + codes_bytes)
    where.fail(std::string(what) + ": the integer coding is cut short (" + std::to_string(n) +
               " bytes for " + std::to_string(count) + " integers)");
  const char* p = work.data();
  const SInt common = load<SInt>(p);
  const char* codes = p + sizeof(Int);
  const char* vals = codes + codes_bytes;
  const char* end = p + n;
  std::vector<Int> out(count);
  SInt prev = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const unsigned code = (static_cast<unsigned char>(codes[i / 4]) >> (2 * (i % 4))) & 3u;
    const std::size_t w = code == 0   ? 0
                          : code == 1 ? sizeof(Small)
                          : code == 2 ? sizeof(Medium)
                                      : sizeof(SInt);
    if (static_cast<std::size_t>(end - vals) < w)
      where.fail(std::string(what) + ": the integer coding is cut short at value " +
                 std::to_string(i));
    // Wrapping arithmetic in the unsigned type, as the format's signed deltas wrap.
    Int delta = 0;
    if (code == 0)
      delta = static_cast<Int>(common);
    else if (code == 1)
      delta = static_cast<Int>(static_cast<SInt>(load<Small>(vals)));
    else if (code == 2)
      delta = static_cast<Int>(static_cast<SInt>(load<Medium>(vals)));
    else
      delta = static_cast<Int>(load<SInt>(vals));
    vals += w;
    prev = static_cast<SInt>(static_cast<Int>(static_cast<Int>(prev) + delta));
    out[i] = static_cast<Int>(prev);
  }
  return out;
}

}  // namespace

void Cursor::fail(const std::string& what) const {
  throw InputError(*label_ + ": " + what + " (offset " + std::to_string(pos_) + ")");
}

void Cursor::seek(std::uint64_t offset, const char* what) {
  if (offset > bytes_.size())
    fail(std::string(what) + " at offset " + std::to_string(offset) + ", past the end of the " +
         std::to_string(bytes_.size()) + "-byte file");
  pos_ = static_cast<std::size_t>(offset);
}

std::string_view Cursor::take(std::uint64_t n, const char* what) {
  if (n > left())
    fail(std::string(what) + " needs " + std::to_string(n) + " bytes; " + std::to_string(left()) +
         " are left");
  const std::string_view v = bytes_.substr(pos_, static_cast<std::size_t>(n));
  pos_ += static_cast<std::size_t>(n);
  return v;
}

std::uint8_t Cursor::u8(const char* what) { return static_cast<std::uint8_t>(take(1, what)[0]); }
std::uint32_t Cursor::u32(const char* what) { return load<std::uint32_t>(take(4, what).data()); }
std::uint64_t Cursor::u64(const char* what) { return load<std::uint64_t>(take(8, what).data()); }
double Cursor::f64(const char* what) { return load<double>(take(8, what).data()); }

std::string lz4_decompress(std::string_view compressed, std::size_t size, const Cursor& where,
                           const char* what) {
  check_buffer_limit(where.label() + ": " + what, size);
  if (size > compressed.size() * kLz4MaxRatio + 64)
    where.fail(std::string(what) + ": " + std::to_string(size) + " bytes cannot come from " +
               std::to_string(compressed.size()) + " compressed bytes");
  std::string out(size, '\0');
  const std::size_t n = lz4_into(compressed, out.data(), out.size(), where, what);
  if (n != size)
    where.fail(std::string(what) + ": decompresses to " + std::to_string(n) + " bytes, not the " +
               std::to_string(size) + " declared");
  return out;
}

std::string lz4_compress(std::string_view raw) {
  std::string out(1 + static_cast<std::size_t>(LZ4_compressBound(static_cast<int>(raw.size()))),
                  '\0');
  const int n = LZ4_compress_default(raw.data(), out.data() + 1, static_cast<int>(raw.size()),
                                     static_cast<int>(out.size() - 1));
  out.resize(1 + static_cast<std::size_t>(n));
  return out;
}

std::vector<std::uint32_t> decode_ints32(std::string_view compressed, std::size_t count,
                                         const Cursor& where, const char* what) {
  return decode_ints<std::uint32_t, std::int8_t, std::int16_t>(compressed, count, where, what);
}

std::vector<std::uint64_t> decode_ints64(std::string_view compressed, std::size_t count,
                                         const Cursor& where, const char* what) {
  return decode_ints<std::uint64_t, std::int16_t, std::int32_t>(compressed, count, where, what);
}

std::string encode_ints32(const std::vector<std::uint32_t>& values) {
  std::string coded(4 + (values.size() * 2 + 7) / 8, '\0');  // common delta 0, then the codes
  std::uint32_t prev = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    coded[4 + i / 4] = static_cast<char>(coded[4 + i / 4] | static_cast<char>(3 << (2 * (i % 4))));
    const std::uint32_t d = values[i] - prev;
    coded.append(reinterpret_cast<const char*>(&d), 4);
    prev = values[i];
  }
  return values.empty() ? std::string() : lz4_compress(coded);
}

std::vector<std::uint32_t> read_compressed_ints32(Cursor& c, std::size_t count, const char* what) {
  const std::uint64_t n = c.u64(what);
  const std::string_view bytes = c.take(n, what);
  return decode_ints32(bytes, count, c, what);
}

std::vector<std::uint64_t> read_compressed_ints64(Cursor& c, std::size_t count, const char* what) {
  const std::uint64_t n = c.u64(what);
  const std::string_view bytes = c.take(n, what);
  return decode_ints64(bytes, count, c, what);
}

}  // namespace cagemark::usd::crate
