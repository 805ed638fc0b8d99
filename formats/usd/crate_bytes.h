#pragma once
/// \file crate_bytes.h
/// The byte-level codecs of USD's binary crate format (.usdc), internal to formats/usd/:
/// a bounds-checked little-endian cursor, USD's LZ4 framing (a chunk-count byte, then one raw
/// LZ4 block or that many int32-size-prefixed blocks) and USD's integer coding (deltas from the
/// previous value, one most common delta, 2-bit width codes, then the variable-width deltas).
/// Every read is checked against the end of its buffer and every declared size against what
/// the buffer can hold, so hostile input ends in an InputError, never an over-read or a huge
/// allocation.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace cagemark::usd::crate {

/// Reads little-endian values from [begin, end) of a buffer; every read past `end` is an
/// InputError "<label>: <what> ... (offset N)".
class Cursor {
 public:
  Cursor(std::string_view bytes, std::size_t offset, const std::string* label)
      : bytes_(bytes), pos_(offset), label_(label) {}
  std::size_t tell() const { return pos_; }
  void seek(std::uint64_t offset, const char* what);
  std::uint8_t u8(const char* what);
  std::uint32_t u32(const char* what);
  std::uint64_t u64(const char* what);
  std::int64_t i64(const char* what) { return static_cast<std::int64_t>(u64(what)); }
  double f64(const char* what);
  /// `n` raw bytes starting here (a view into the buffer).
  std::string_view take(std::uint64_t n, const char* what);
  /// Bytes left after the position.
  std::size_t left() const { return pos_ <= bytes_.size() ? bytes_.size() - pos_ : 0; }
  [[noreturn]] void fail(const std::string& what) const;
  const std::string& label() const { return *label_; }
  std::string_view bytes() const { return bytes_; }

 private:
  std::string_view bytes_;
  std::size_t pos_;
  const std::string* label_;
};

/// USD's LZ4 framing decoded into exactly `size` bytes (InputError when the stream is corrupt,
/// decodes to another size, or claims more than 127 chunks).
std::string lz4_decompress(std::string_view compressed, std::size_t size, const Cursor& where,
                           const char* what);

/// USD's LZ4 framing of `raw` (one block; for tests and fixtures).
std::string lz4_compress(std::string_view raw);

/// `count` integers of USD's integer coding, LZ4-framed in `compressed` (32-bit: deltas of 8,
/// 16 or 32 bits; 64-bit: 16, 32 or 64 bits). Values wrap as the format's do.
std::vector<std::uint32_t> decode_ints32(std::string_view compressed, std::size_t count,
                                         const Cursor& where, const char* what);
std::vector<std::uint64_t> decode_ints64(std::string_view compressed, std::size_t count,
                                         const Cursor& where, const char* what);

/// The integer coding of `values` (all deltas written 32-bit wide), LZ4-framed: what
/// decode_ints32 reads. For tests and fixtures.
std::string encode_ints32(const std::vector<std::uint32_t>& values);

/// At the cursor: uint64 compressed size, then that many bytes of decode_ints32/64 input.
std::vector<std::uint32_t> read_compressed_ints32(Cursor& c, std::size_t count, const char* what);
std::vector<std::uint64_t> read_compressed_ints64(Cursor& c, std::size_t count, const char* what);

}  // namespace cagemark::usd::crate
