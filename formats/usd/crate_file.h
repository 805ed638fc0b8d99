#pragma once
/// \file crate_file.h
/// The structure of a USD binary crate layer (.usdc, or a .usd starting with `PXR-USDC`) and
/// the values cagemark reads from it. Internal to formats/usd/ (crate.h is the public face).
///
/// Layout (little-endian throughout): an 88-byte bootstrap (`PXR-USDC`, version major, minor,
/// patch, five unused bytes, int64 offset of the table of contents, 64 reserved bytes); the
/// table of contents (uint64 count, then 32-byte sections: a NUL-padded 16-byte name, int64
/// start, int64 size); the six structural sections, compressed since 0.4.0: TOKENS
/// (NUL-terminated strings, LZ4), STRINGS (token indices), FIELDS (token index + 64-bit value
/// representation each), FIELDSETS (field indices, each set ended by ~0), PATHS (a tree coded
/// as path indices, element tokens, negative for properties, and jumps to siblings) and SPECS
/// (path, field set, spec type). Values live anywhere before the sections and are reached
/// through value representations: 8 bytes = array, inlined and compressed bits, a type byte and
/// a 48-bit payload (the value itself when inlined, else its file offset).
///
/// Versions read: 0.7.0 to 0.10.x (the array sizes are 64-bit from 0.7.0; 0.8.0 adds layer
/// offsets to payloads, 0.9.0 time codes, 0.10.0 path expressions, none of which changes what
/// a mesh stores). Other versions are refused with a message naming the version.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "formats/usd/crate_bytes.h"

namespace cagemark::usd::crate {

constexpr std::size_t kBootstrapBytes = 88;
constexpr int kMinMinor = 7;   ///< oldest crate version read: 0.7.0
constexpr int kMaxMinor = 10;  ///< newest: 0.10.x

/// Value types (the crate format's type enumeration; only those cagemark decodes are named).
enum class Type : std::uint8_t {
  Invalid = 0,
  Bool = 1,
  UChar = 2,
  Int = 3,
  UInt = 4,
  Int64 = 5,
  UInt64 = 6,
  Half = 7,
  Float = 8,
  Double = 9,
  String = 10,
  Token = 11,
  AssetPath = 12,
  Matrix4d = 15,
  Vec3d = 23,
  Vec3f = 24,
  Vec3h = 25,
  Dictionary = 31,
  TokenListOp = 32,
  StringListOp = 33,
  PathListOp = 34,
  ReferenceListOp = 35,
  PathVector = 40,
  TokenVector = 41,
  Specifier = 42,
  Variability = 44,
  VariantSelectionMap = 45,
  TimeSamples = 46,
  Payload = 47,
  DoubleVector = 48,
  StringVector = 50,
  ValueBlock = 51,
  PayloadListOp = 55
};

struct ValueRep {
  std::uint64_t data = 0;
  bool is_array() const { return (data >> 63) & 1u; }
  bool is_inlined() const { return (data >> 62) & 1u; }
  bool is_compressed() const { return (data >> 61) & 1u; }
  bool is_array_edit() const { return (data >> 60) & 1u; }
  std::uint8_t type_byte() const { return static_cast<std::uint8_t>(data >> 48); }
  Type type() const { return static_cast<Type>(type_byte()); }
  std::uint64_t payload() const { return data & ((std::uint64_t(1) << 48) - 1); }
};

/// Spec types (SdfSpecType).
enum class SpecType : std::uint32_t {
  Unknown = 0,
  Attribute = 1,
  Connection = 2,
  Expression = 3,
  Mapper = 4,
  MapperArg = 5,
  Prim = 6,
  PseudoRoot = 7,
  Relationship = 8,
  RelationshipTarget = 9,
  Variant = 10,
  VariantSet = 11
};

struct Section {
  std::string name;
  std::uint64_t start = 0, size = 0;
};

struct Field {
  std::uint32_t token = 0;
  ValueRep rep;
};

struct Spec {
  std::uint32_t path = 0;
  std::uint32_t fieldset = 0;
  SpecType type = SpecType::Unknown;
};

/// A parsed crate layer's structure (values are decoded on demand by the readers below).
struct CrateFile {
  std::string_view bytes;  ///< the whole layer (owned by the caller)
  std::string label;       ///< "<name> (USD crate)" for messages
  int major = 0, minor = 0, patch = 0;
  std::vector<Section> sections;
  std::vector<std::string> tokens;
  std::vector<std::uint32_t> strings;  ///< token index of each string
  std::vector<Field> fields;
  std::vector<std::uint32_t> fieldsets;
  std::vector<std::string> paths;  ///< "/A/B", "/A/B.points", "/A{set=v}B"; "" = unused index
  std::vector<Spec> specs;

  std::string version_string() const;
  const std::string& token(std::uint64_t i, const char* what) const;
  const std::string& string_at(std::uint64_t i, const char* what) const;
  const std::string& path(std::uint64_t i, const char* what) const;
  /// The fields (name, rep) of a spec's field set.
  std::vector<std::pair<std::string, ValueRep>> spec_fields(const Spec& s) const;
  /// A cursor at `offset` of the layer, for value reads.
  Cursor at(std::uint64_t offset, const char* what) const;
  [[noreturn]] void fail(const std::string& what) const;
};

/// Reads the bootstrap, table of contents and the six structural sections. InputError for
/// anything that is not a crate layer of a version read here, or whose structure is broken.
CrateFile read_crate_structure(std::string_view bytes, const std::string& name);

// ---- values ----------------------------------------------------------------------------------

/// A numeric array as stored: where the raw values start (for in-place writes; 0 when the
/// array is stored compressed) and the values as doubles (integers exact up to 2^53).
struct NumericArray {
  Type type = Type::Invalid;
  std::uint64_t count = 0;
  std::uint64_t data_offset = 0;  ///< first byte of the raw elements; 0 when compressed/empty
  bool compressed = false;
  std::vector<double> values;  ///< count × components
};

/// Time samples: the times and the value representation of each sample.
struct TimeSamples {
  std::vector<double> times;
  std::vector<ValueRep> values;
};

/// A composition arc's asset path and target prim (references and payloads).
struct AssetArc {
  std::string asset;
  std::string prim;  ///< "" = the layer's default prim
};

std::string read_token(const CrateFile& f, ValueRep r, const char* what);
/// Token vectors and token arrays.
std::vector<std::string> read_token_vector(const CrateFile& f, ValueRep r, const char* what);
std::vector<std::string> read_string_vector(const CrateFile& f, ValueRep r, const char* what);
/// Specifier, Variability and other inlined enums.
std::uint32_t read_inlined_u32(const CrateFile& f, ValueRep r, Type expected, const char* what);
/// Int / UInt / Int64 / UInt64 arrays (compressed or not), at most `max_count` elements.
std::vector<std::int64_t> read_int_array(const CrateFile& f, ValueRep r, std::size_t max_count,
                                         const char* what);
/// Half / Float / Double arrays (compressed as integers or a lookup table, or not).
std::vector<double> read_float_array(const CrateFile& f, ValueRep r, std::size_t max_count,
                                     const char* what);
/// Vec3f / Vec3d arrays (uncompressed, as the format writes them), at most max_count vectors.
NumericArray read_vec3_array(const CrateFile& f, ValueRep r, std::size_t max_count,
                             const char* what);
/// A scalar or inlined value of any numeric/vector/matrix type, as doubles (for xformOps).
std::vector<double> read_numeric_scalar(const CrateFile& f, ValueRep r, const char* what);
TimeSamples read_time_samples(const CrateFile& f, ValueRep r, const char* what);
/// The asset arcs of a ReferenceListOp, PayloadListOp or Payload (every list of the list op).
std::vector<AssetArc> read_asset_arcs(const CrateFile& f, ValueRep r, const char* what);

/// "Vec3f[]", "Int", "TimeSamples" ... for messages.
std::string type_name(ValueRep r);

}  // namespace cagemark::usd::crate
