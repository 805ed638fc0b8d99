// Value decoding for the crate layer (crate_file.h): inlined values, arrays (raw, or compressed
// as USD's integer coding, integral floats or a lookup table), vectors, time samples and the
// asset paths of composition list ops. Each read checks its type, its offset and its count.
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/limits.h"
#include "formats/usd/crate_file.h"

namespace cagemark::usd::crate {

namespace {

constexpr std::uint64_t kMinCompressedCount =
    16;  // shorter arrays are stored raw even when flagged

double half_to_double(std::uint16_t h) {
  const int sign = (h >> 15) & 1, exp = (h >> 10) & 0x1f, mant = h & 0x3ff;
  double v;
  if (exp == 0)
    v = std::ldexp(mant, -24);
  else if (exp == 31)
    v = mant ? std::nan("") : INFINITY;
  else
    v = std::ldexp(mant + 1024, exp - 25);
  return sign ? -v : v;
}

std::size_t element_bytes(Type t) {
  switch (t) {
    case Type::Half:
      return 2;
    case Type::Int:
    case Type::UInt:
    case Type::Float:
      return 4;
    case Type::Int64:
    case Type::UInt64:
    case Type::Double:
      return 8;
    default:
      return 0;
  }
}

double raw_scalar(const char* p, Type t) {
  switch (t) {
    case Type::Half: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return half_to_double(v);
    }
    case Type::Float: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case Type::Double: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    case Type::Int: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case Type::UInt: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case Type::Int64: {
      std::int64_t v;
      std::memcpy(&v, p, 8);
      return static_cast<double>(v);
    }
    case Type::UInt64: {
      std::uint64_t v;
      std::memcpy(&v, p, 8);
      return static_cast<double>(v);
    }
    default:
      return 0;
  }
}

std::int64_t raw_int(const char* p, Type t) {
  switch (t) {
    case Type::Int: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case Type::UInt: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default: {
      std::int64_t v;
      std::memcpy(&v, p, 8);
      return v;
    }  // Int64, UInt64 (reinterpreted)
  }
}

[[noreturn]] void wrong_type(const CrateFile& f, ValueRep r, const char* what,
                             const char* expected) {
  f.fail(std::string(what) + " is stored as " + type_name(r) + "; " + expected + " is needed");
}

/// At the array's payload: its element count (checked against `max_count` and the bytes left
/// for `min_bytes` per element). An array with payload 0 is empty (count 0, no cursor move).
std::uint64_t array_count(Cursor& c, std::uint64_t max_count, std::size_t min_bytes,
                          const char* what) {
  const std::uint64_t n = c.u64(what);
  if (n > max_count)
    c.fail(std::string(what) + " has " + std::to_string(n) + " elements, over the limit of " +
           std::to_string(max_count) + " (see --max-vertices / --max-face-indices)");
  if (min_bytes && n > c.left() / min_bytes)
    c.fail(std::string(what) + " declares " + std::to_string(n) +
           " elements; the file has room for " + std::to_string(c.left() / min_bytes));
  return n;
}

std::vector<std::uint32_t> u32_list(Cursor& c, const char* what) {
  const std::uint64_t n = array_count(c, UINT32_MAX, 4, what);
  std::vector<std::uint32_t> out(static_cast<std::size_t>(n));
  for (auto& v : out) v = c.u32(what);
  return out;
}

/// Skips a dictionary (uint64 count, then per entry a string index and a value: an int64 jump
/// over nested data, then the value's representation).
void skip_dictionary(Cursor& c, const char* what) {
  const std::uint64_t n = array_count(c, UINT32_MAX, 20, what);
  for (std::uint64_t k = 0; k < n; ++k) {
    (void)c.u32(what);
    const std::size_t here = c.tell();
    const std::int64_t jump = c.i64(what);
    if (jump < 8) c.fail(std::string(what) + ": a value jumps backwards");
    c.seek(here + static_cast<std::uint64_t>(jump), what);
    (void)c.u64(what);
  }
}

}  // namespace

std::string type_name(ValueRep r) {
  static const char* names[] = {"Invalid",
                                "Bool",
                                "UChar",
                                "Int",
                                "UInt",
                                "Int64",
                                "UInt64",
                                "Half",
                                "Float",
                                "Double",
                                "String",
                                "Token",
                                "AssetPath",
                                "Matrix2d",
                                "Matrix3d",
                                "Matrix4d",
                                "Quatd",
                                "Quatf",
                                "Quath",
                                "Vec2d",
                                "Vec2f",
                                "Vec2h",
                                "Vec2i",
                                "Vec3d",
                                "Vec3f",
                                "Vec3h",
                                "Vec3i",
                                "Vec4d",
                                "Vec4f",
                                "Vec4h",
                                "Vec4i",
                                "Dictionary",
                                "TokenListOp",
                                "StringListOp",
                                "PathListOp",
                                "ReferenceListOp",
                                "IntListOp",
                                "Int64ListOp",
                                "UIntListOp",
                                "UInt64ListOp",
                                "PathVector",
                                "TokenVector",
                                "Specifier",
                                "Permission",
                                "Variability",
                                "VariantSelectionMap",
                                "TimeSamples",
                                "Payload",
                                "DoubleVector",
                                "LayerOffsetVector",
                                "StringVector",
                                "ValueBlock",
                                "Value",
                                "UnregisteredValue",
                                "UnregisteredValueListOp",
                                "PayloadListOp",
                                "TimeCode",
                                "PathExpression"};
  const std::uint8_t t = r.type_byte();
  std::string s = t < sizeof names / sizeof names[0] ? names[t] : "type " + std::to_string(t);
  if (r.is_array()) s += "[]";
  if (r.is_compressed()) s += " (compressed)";
  return s;
}

std::string read_token(const CrateFile& f, ValueRep r, const char* what) {
  if (r.type() != Type::Token || r.is_array() || !r.is_inlined()) wrong_type(f, r, what, "a token");
  return f.token(r.payload() & 0xffffffffu, what);
}

std::vector<std::string> read_token_vector(const CrateFile& f, ValueRep r, const char* what) {
  const bool vec = r.type() == Type::TokenVector && !r.is_array() && !r.is_inlined();
  const bool arr = r.type() == Type::Token && r.is_array() && !r.is_inlined() && !r.is_compressed();
  if (!vec && !arr) wrong_type(f, r, what, "a token list");
  if (arr && r.payload() == 0) return {};
  Cursor c = f.at(r.payload(), what);
  std::vector<std::string> out;
  for (std::uint32_t t : u32_list(c, what)) out.push_back(f.token(t, what));
  return out;
}

std::vector<std::string> read_string_vector(const CrateFile& f, ValueRep r, const char* what) {
  if (r.type() != Type::StringVector || r.is_array() || r.is_inlined())
    wrong_type(f, r, what, "a string list");
  Cursor c = f.at(r.payload(), what);
  std::vector<std::string> out;
  for (std::uint32_t s : u32_list(c, what)) out.push_back(f.string_at(s, what));
  return out;
}

std::uint32_t read_inlined_u32(const CrateFile& f, ValueRep r, Type expected, const char* what) {
  if (r.type() != expected || r.is_array() || !r.is_inlined())
    wrong_type(f, r, what, "an inlined enumeration");
  return static_cast<std::uint32_t>(r.payload() & 0xffffffffu);
}

std::vector<std::int64_t> read_int_array(const CrateFile& f, ValueRep r, std::size_t max_count,
                                         const char* what) {
  const std::size_t w = element_bytes(r.type());
  const bool integral = r.type() == Type::Int || r.type() == Type::UInt ||
                        r.type() == Type::Int64 || r.type() == Type::UInt64;
  if (!integral || !r.is_array() || r.is_inlined()) wrong_type(f, r, what, "an int[]");
  if (r.payload() == 0) return {};
  Cursor c = f.at(r.payload(), what);
  const std::uint64_t n = array_count(c, max_count, r.is_compressed() ? 0 : w, what);
  std::vector<std::int64_t> out(static_cast<std::size_t>(n));
  if (!r.is_compressed() || n < kMinCompressedCount) {
    const std::string_view raw = c.take(n * w, what);
    for (std::size_t k = 0; k < n; ++k) out[k] = raw_int(raw.data() + k * w, r.type());
  } else if (w == 4) {
    const auto v = read_compressed_ints32(c, static_cast<std::size_t>(n), what);
    for (std::size_t k = 0; k < n; ++k)
      out[k] =
          r.type() == Type::Int ? static_cast<std::int32_t>(v[k]) : static_cast<std::int64_t>(v[k]);
  } else {
    const auto v = read_compressed_ints64(c, static_cast<std::size_t>(n), what);
    for (std::size_t k = 0; k < n; ++k) out[k] = static_cast<std::int64_t>(v[k]);
  }
  return out;
}

std::vector<double> read_float_array(const CrateFile& f, ValueRep r, std::size_t max_count,
                                     const char* what) {
  const Type t = r.type();
  const std::size_t w = element_bytes(t);
  if ((t != Type::Half && t != Type::Float && t != Type::Double) || !r.is_array() || r.is_inlined())
    wrong_type(f, r, what, "a float[]");
  if (r.payload() == 0) return {};
  Cursor c = f.at(r.payload(), what);
  const std::uint64_t n = array_count(c, max_count, r.is_compressed() ? 0 : w, what);
  std::vector<double> out(static_cast<std::size_t>(n));
  if (!r.is_compressed() || n < kMinCompressedCount) {
    const std::string_view raw = c.take(n * w, what);
    for (std::size_t k = 0; k < n; ++k) out[k] = raw_scalar(raw.data() + k * w, t);
    return out;
  }
  const std::uint8_t code = c.u8(what);
  if (code == 'i') {
    const auto v = read_compressed_ints32(c, static_cast<std::size_t>(n), what);
    for (std::size_t k = 0; k < n; ++k) out[k] = static_cast<std::int32_t>(v[k]);
  } else if (code == 't') {
    const std::uint32_t lut_size = c.u32(what);
    const std::string_view lut = c.take(std::uint64_t(lut_size) * w, what);
    const auto idx = read_compressed_ints32(c, static_cast<std::size_t>(n), what);
    for (std::size_t k = 0; k < n; ++k) {
      if (idx[k] >= lut_size) c.fail(std::string(what) + ": a lookup index is past the table");
      out[k] = raw_scalar(lut.data() + std::size_t(idx[k]) * w, t);
    }
  } else {
    c.fail(std::string(what) + ": unknown float array coding " + std::to_string(code));
  }
  return out;
}

NumericArray read_vec3_array(const CrateFile& f, ValueRep r, std::size_t max_count,
                             const char* what) {
  NumericArray a;
  a.type = r.type();
  const std::size_t w = a.type == Type::Vec3f   ? 4
                        : a.type == Type::Vec3d ? 8
                        : a.type == Type::Vec3h ? 2
                                                : 0;
  if (!w || !r.is_array() || r.is_inlined()) wrong_type(f, r, what, "a point3f[] or point3d[]");
  if (r.is_compressed())
    f.fail(std::string(what) +
           " is flagged compressed; USD stores vector arrays raw, so this "
           "layer is damaged or from a writer cagemark does not know");
  if (r.payload() == 0) return a;
  Cursor c = f.at(r.payload(), what);
  a.count = array_count(c, max_count, 3 * w, what);
  a.data_offset = c.tell();
  const std::string_view raw = c.take(a.count * 3 * w, what);
  const Type scalar = w == 4 ? Type::Float : w == 8 ? Type::Double : Type::Half;
  a.values.resize(static_cast<std::size_t>(a.count) * 3);
  for (std::size_t k = 0; k < a.values.size(); ++k)
    a.values[k] = raw_scalar(raw.data() + k * w, scalar);
  return a;
}

std::vector<double> read_numeric_scalar(const CrateFile& f, ValueRep r, const char* what) {
  struct Shape {
    Type scalar;
    int n;
    bool matrix;
  };
  Shape s{Type::Invalid, 0, false};
  switch (r.type_byte()) {
    case 3:
      s = {Type::Int, 1, false};
      break;
    case 7:
      s = {Type::Half, 1, false};
      break;
    case 8:
      s = {Type::Float, 1, false};
      break;
    case 9:
      s = {Type::Double, 1, false};
      break;
    case 15:
      s = {Type::Double, 16, true};
      break;
    case 16:
      s = {Type::Double, 4, false};
      break;
    case 17:
      s = {Type::Float, 4, false};
      break;
    case 18:
      s = {Type::Half, 4, false};
      break;
    case 23:
      s = {Type::Double, 3, false};
      break;
    case 24:
      s = {Type::Float, 3, false};
      break;
    case 25:
      s = {Type::Half, 3, false};
      break;
    default:
      return {};
  }
  if (r.is_array()) return {};
  std::vector<double> out(static_cast<std::size_t>(s.n), 0.0);
  const std::uint32_t bits = static_cast<std::uint32_t>(r.payload() & 0xffffffffu);
  if (r.is_inlined()) {
    if (s.matrix) {  // the diagonal as int8, zeros elsewhere
      for (std::size_t i = 0; i < 4; ++i) out[5 * i] = static_cast<std::int8_t>(bits >> (8 * i));
    } else if (s.n > 1) {  // components as int8
      for (int i = 0; i < s.n; ++i)
        out[static_cast<std::size_t>(i)] = static_cast<std::int8_t>(bits >> (8 * i));
    } else if (s.scalar == Type::Int) {
      out[0] = static_cast<std::int32_t>(bits);
    } else if (s.scalar == Type::Half) {
      out[0] = half_to_double(static_cast<std::uint16_t>(bits));
    } else {  // float and double are inlined as float
      float v;
      std::memcpy(&v, &bits, 4);
      out[0] = v;
    }
    return out;
  }
  Cursor c = f.at(r.payload(), what);
  const std::size_t w = element_bytes(s.scalar);
  const std::string_view raw = c.take(w * static_cast<std::size_t>(s.n), what);
  for (int i = 0; i < s.n; ++i)
    out[static_cast<std::size_t>(i)] =
        raw_scalar(raw.data() + w * static_cast<std::size_t>(i), s.scalar);
  return out;
}

TimeSamples read_time_samples(const CrateFile& f, ValueRep r, const char* what) {
  if (r.type() != Type::TimeSamples || r.is_inlined() || r.is_array())
    wrong_type(f, r, what, "time samples");
  Cursor c = f.at(r.payload(), what);
  // Two jumps (int64, relative to where each is stored) over nested data: to the times'
  // representation, then to the value count and the values' representations.
  const auto jump = [&]() {
    const std::size_t here = c.tell();
    const std::int64_t j = c.i64(what);
    if (j < 8) c.fail(std::string(what) + ": a time-sample jump goes backwards");
    c.seek(here + static_cast<std::uint64_t>(j), what);
  };
  jump();
  ValueRep times{c.u64(what)};
  jump();
  TimeSamples ts;
  const std::uint64_t n = array_count(c, UINT32_MAX, 8, what);
  for (std::uint64_t k = 0; k < n; ++k) ts.values.push_back(ValueRep{c.u64(what)});
  if (times.type() == Type::DoubleVector && !times.is_array() && !times.is_inlined()) {
    Cursor t = f.at(times.payload(), what);
    const std::uint64_t m = array_count(t, UINT32_MAX, 8, what);
    for (std::uint64_t k = 0; k < m; ++k) ts.times.push_back(t.f64(what));
  } else if (times.type() == Type::Double && times.is_array()) {
    ts.times = read_float_array(f, times, UINT32_MAX, what);
  } else {
    wrong_type(f, times, what, "a list of sample times (double[])");
  }
  if (ts.times.size() != ts.values.size())
    f.fail(std::string(what) + ": " + std::to_string(ts.times.size()) + " sample times but " +
           std::to_string(ts.values.size()) + " values");
  return ts;
}

std::vector<AssetArc> read_asset_arcs(const CrateFile& f, ValueRep r, const char* what) {
  const Type t = r.type();
  if ((t != Type::ReferenceListOp && t != Type::PayloadListOp && t != Type::Payload) ||
      r.is_inlined() || r.is_array())
    wrong_type(f, r, what, "references or payloads");
  Cursor c = f.at(r.payload(), what);
  const bool with_offset =
      t == Type::ReferenceListOp || f.minor >= 8;  // payload layer offsets: 0.8.0
  const auto item = [&]() {
    AssetArc a;
    a.asset = f.string_at(c.u32(what), what);
    const std::uint32_t p = c.u32(what);
    if (p >= f.paths.size())
      c.fail(std::string(what) + " names path " + std::to_string(p) + ", which does not exist");
    a.prim = f.paths[p];
    if (with_offset) c.take(16, what);
    if (t == Type::ReferenceListOp) skip_dictionary(c, what);
    return a;
  };
  std::vector<AssetArc> out;
  if (t == Type::Payload) {
    out.push_back(item());
    return out;
  }
  // List op: a header byte, then lists in the order explicit, added, prepended, appended,
  // deleted, ordered; only the first four bring arcs in.
  const std::uint8_t h = c.u8(what);
  const std::uint8_t bits[] = {1u << 1, 1u << 2, 1u << 5, 1u << 6};
  for (std::uint8_t bit : bits) {
    if (!(h & bit)) continue;
    const std::uint64_t n = array_count(c, UINT32_MAX, 8, what);
    for (std::uint64_t k = 0; k < n; ++k) out.push_back(item());
  }
  return out;
}

}  // namespace cagemark::usd::crate
