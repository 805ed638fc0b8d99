#include "record/record.h"

#include <cstdint>
#include <filesystem>
#include <limits>
#include <type_traits>
#include <vector>

#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "evidence/timestamp.h"
#include "json/bounded_json.h"
#include "record/record_detail.h"
#include "watermark/mark.h"

namespace cagemark {

using namespace record_detail;  // NOLINT(google-build-using-namespace): this file defines them

using nlohmann::json;

std::string key_id(const Bytes& key) {
  Digest d = hmac_sha256(key, std::string("cagemark/key-id/v1"));
  return to_hex(d.data(), 8);
}

namespace {

/// What the MAC covers: this label, then the canonical (compact) text of the record without "mac".
const std::string kMacLabel = "cagemark-record-mac-v1\n";

json cage_to_json(const Cage& c) {
  json j;
  j["name"] = c.name;
  j["num_vertices"] = c.topology.num_vertices;
  j["face_sizes"] = c.topology.face_sizes;
  j["face_vertices"] = c.topology.face_vertices;
  std::vector<double> pos(static_cast<std::size_t>(c.positions.size()));
  for (Eigen::Index i = 0; i < c.positions.rows(); ++i)
    for (int k = 0; k < 3; ++k) pos[static_cast<std::size_t>(3 * i + k)] = c.positions(i, k);
  j["positions"] = pos;
  j["scheme"] = scheme_name(c.tags.scheme);
  j["scheme_given"] = c.tags.scheme_given;
  j["boundary_interpolation"] = boundary_name(c.tags.boundary);
  j["smooth_triangles"] = c.tags.smooth_triangles;
  json cr = json::array();
  for (auto& e : c.tags.creases) cr.push_back({e.v0, e.v1, e.sharpness});
  j["creases"] = cr;
  json co = json::array();
  for (auto& e : c.tags.corners) co.push_back({e.v, e.sharpness});
  j["corners"] = co;
  j["holes"] = c.tags.holes;
  return j;
}

/// v as an integer of type U; RecordError unless v is an integer JSON number within U's range.
/// nlohmann's get<U>() converts a float with a static_cast (undefined behaviour out of range: a
/// fuzz_record finding, 1.5e22 in face_vertices) and wraps negative integers.
template <typename U>
U as_integer(const json& v, const std::string& what) {
  constexpr auto max = static_cast<std::uint64_t>(std::numeric_limits<U>::max());
  bool ok = false;
  if (v.is_number_unsigned()) {
    ok = v.get<std::uint64_t>() <= max;
  } else if (v.is_number_integer()) {
    const std::int64_t x = v.get<std::int64_t>();
    ok = x >= 0
             ? static_cast<std::uint64_t>(x) <= max
             : std::is_signed_v<U> && x >= static_cast<std::int64_t>(std::numeric_limits<U>::min());
  }
  if (!ok) throw RecordError("record field '" + what + "' is not an integer in range");
  return v.get<U>();
}

template <typename T>
struct IntegerVector : std::false_type {};
template <typename U>
struct IntegerVector<std::vector<U>>
    : std::bool_constant<std::is_integral_v<U> && !std::is_same_v<U, bool>> {};

template <typename T>
T get(const json& j, const char* key, const std::string& where) {
  auto it = j.find(key);
  if (it == j.end()) throw RecordError("record is missing '" + where + key + "'");
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    return as_integer<T>(*it, where + key);
  } else if constexpr (IntegerVector<T>::value) {
    if (!it->is_array()) throw RecordError("record field '" + where + key + "' has the wrong type");
    T out;
    out.reserve(it->size());
    for (const auto& v : *it) out.push_back(as_integer<typename T::value_type>(v, where + key));
    return out;
  } else {
    try {
      return it->get<T>();
    } catch (const json::exception&) {
      throw RecordError("record field '" + where + key + "' has the wrong type");
    }
  }
}

double as_number(const json& v, const std::string& what) {
  if (!v.is_number()) throw RecordError("record field '" + what + "' is not a number");
  return v.get<double>();
}

Cage cage_from_json(const json& j) {
  Cage c;
  const std::string w = "cage.";
  c.name = get<std::string>(j, "name", w);
  c.topology.num_vertices = get<std::size_t>(j, "num_vertices", w);
  c.topology.face_sizes = get<std::vector<std::uint32_t>>(j, "face_sizes", w);
  c.topology.face_vertices = get<std::vector<std::uint32_t>>(j, "face_vertices", w);
  auto pos = get<std::vector<double>>(j, "positions", w);
  if (pos.size() != 3 * c.topology.num_vertices)
    throw RecordError("record cage has " + std::to_string(pos.size()) + " coordinates for " +
                      std::to_string(c.topology.num_vertices) + " vertices");
  c.positions.resize(static_cast<Eigen::Index>(c.topology.num_vertices), 3);
  for (std::size_t i = 0; i < pos.size(); ++i)
    c.positions(static_cast<Eigen::Index>(i / 3), static_cast<int>(i % 3)) = pos[i];
  try {
    c.tags.scheme = parse_scheme(get<std::string>(j, "scheme", w));
    c.tags.boundary = parse_boundary(get<std::string>(j, "boundary_interpolation", w));
  } catch (const UsageError& e) {
    throw RecordError(std::string("record cage: ") + e.what());
  }
  c.tags.scheme_given = get<bool>(j, "scheme_given", w);
  c.tags.smooth_triangles = get<bool>(j, "smooth_triangles", w);
  for (auto& e : get<json>(j, "creases", w)) {
    if (!e.is_array() || e.size() != 3) throw RecordError("record cage: malformed crease");
    c.tags.creases.push_back({as_integer<std::uint32_t>(e[0], w + "creases"),
                              as_integer<std::uint32_t>(e[1], w + "creases"),
                              as_number(e[2], w + "creases")});
  }
  for (auto& e : get<json>(j, "corners", w)) {
    if (!e.is_array() || e.size() != 2) throw RecordError("record cage: malformed corner");
    c.tags.corners.push_back(
        {as_integer<std::uint32_t>(e[0], w + "corners"), as_number(e[1], w + "corners")});
  }
  c.tags.holes = get<std::vector<std::uint32_t>>(j, "holes", w);
  try {
    validate_polygon_cage(c);
  } catch (const InputError& e) {
    throw RecordError(std::string("record holds an invalid cage: ") + e.what());
  }
  return c;
}

/// A code's parameters (code, rate, K, generators, termination, code length) into `j`.
void code_to_json(json& j, CodeKind code, const ConvCode& conv, std::size_t code_length) {
  j["code"] = code_name(code);
  j["rate"] = "1/" + std::to_string(conv.generators.size());
  j["constraint_length"] = conv.constraint_length;
  json g = json::array();
  for (auto v : conv.generators) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%o", v);
    g.push_back(buf);
  }
  j["generators_octal"] = g;
  j["terminated"] = conv.terminate;
  j["code_length"] = code_length;
}

/// The code parameters code_to_json wrote (`where` names the object in errors).
void code_from_json(const json& j, const std::string& w, CodeKind& code, ConvCode& conv,
                    std::size_t& code_length) {
  try {
    code = parse_code(get<std::string>(j, "code", w));
  } catch (const UsageError& e) {
    throw RecordError(std::string("record: ") + e.what());
  }
  conv.constraint_length = get<int>(j, "constraint_length", w);
  conv.generators.clear();
  for (auto& g : get<std::vector<std::string>>(j, "generators_octal", w)) {
    std::size_t used = 0;
    unsigned long v = 0;
    try {
      v = std::stoul(g, &used, 8);
    } catch (...) {
      used = 0;
    }
    if (used != g.size() || g.empty()) throw RecordError("record: bad octal generator '" + g + "'");
    conv.generators.push_back(static_cast<std::uint32_t>(v));
  }
  conv.terminate = get<bool>(j, "terminated", w);
  try {
    validate(conv);
  } catch (const UsageError& e) {
    throw RecordError(std::string("record: ") + e.what());
  }
  code_length = get<std::size_t>(j, "code_length", w);
}

/// Whether code_length is what the code gives k bits (or, `uncoded_allowed`, k itself).
bool code_length_valid(const ConvCode& conv, CodeKind code, std::size_t code_length,
                       std::size_t bits, bool uncoded_allowed) {
  std::size_t expected = 0;
  try {
    expected = coded_length(conv, bits);
  } catch (const UsageError& e) {
    throw RecordError(std::string("record: ") + e.what());
  }
  return code_length == expected ||
         (uncoded_allowed && code == CodeKind::Repetition && code_length == bits);
}

json plan_to_json(const Plan& p) {
  json j;
  j["bits"] = p.bits;
  j["alpha"] = p.alpha;
  j["alpha_units"] = "fraction of the bounding box's largest side";
  j["modulation"] = modulation_name(p.modulation);
  j["T"] = p.T;
  j["lff_gradient"] = p.lff_gradient;
  code_to_json(j, p.code, p.conv, p.code_length);
  j["first_coefficient_column"] = p.first_column;
  j["coefficients_used"] = p.used_coefficients;
  j["copies"] = p.copies();
  j["scramble"] = p.scramble;
  j["weighted_combining"] = p.weighted_combining;
  j["salt"] = p.salt;
  j["layout"] = layout_name(p.layout);
  if (p.layout == Layout::Invariant) {
    json carrier_code;
    code_to_json(carrier_code, p.carrier_code, p.carrier_conv, p.carrier_code_length);
    j["symmetry"] = {{"order", p.symmetry_order},
                     {"digest", p.symmetry_digest},
                     {"tolerance", p.symmetry_tolerance},
                     {"carriers", p.carriers},
                     {"carrier_amplitude", p.carrier_amplitude},
                     {"carrier_share", p.carrier_share},
                     {"carrier_code", carrier_code}};
  }
  j["message_bound"] = p.bind_message;
  return j;
}

Plan plan_from_json(const json& j, int version) {
  const std::string w = "watermark.";
  Plan p;
  p.bits = get<std::size_t>(j, "bits", w);
  p.alpha = get<double>(j, "alpha", w);
  try {
    p.modulation = parse_modulation(get<std::string>(j, "modulation", w));
  } catch (const UsageError& e) {
    throw RecordError(std::string("record: ") + e.what());
  }
  p.T = get<std::size_t>(j, "T", w);
  p.lff_gradient = get<double>(j, "lff_gradient", w);
  code_from_json(j, w, p.code, p.conv, p.code_length);
  p.first_column = get<std::size_t>(j, "first_coefficient_column", w);
  p.used_coefficients = get<std::size_t>(j, "coefficients_used", w);
  p.scramble = get<bool>(j, "scramble", w);
  p.weighted_combining = get<bool>(j, "weighted_combining", w);
  p.salt = get<std::string>(j, "salt", w);
  try {
    p.layout =
        parse_layout(j.value("layout", std::string("spectral")));  // absent before layouts existed
  } catch (const UsageError& e) {
    throw RecordError(std::string("record: ") + e.what());
  } catch (const json::exception&) {
    throw RecordError("record: watermark.layout must be a string");
  }
  if (p.layout == Layout::Invariant) {
    const json sj = get<json>(j, "symmetry", w);
    p.symmetry_order = get<std::size_t>(sj, "order", w + "symmetry.");
    p.symmetry_digest = get<std::string>(sj, "digest", w + "symmetry.");
    p.symmetry_tolerance = get<double>(sj, "tolerance", w + "symmetry.");
    p.carriers = get<std::size_t>(sj, "carriers", w + "symmetry.");
    p.carrier_amplitude = get<double>(sj, "carrier_amplitude", w + "symmetry.");
    p.carrier_share = get<double>(sj, "carrier_share", w + "symmetry.");
    code_from_json(get<json>(sj, "carrier_code", w + "symmetry."), w + "symmetry.carrier_code.",
                   p.carrier_code, p.carrier_conv, p.carrier_code_length);
  }
  // Format 1 keyed the scrambler by the salt alone; format 2 binds the message when the record
  // is signed (checked in record_from_json: a signed record cannot opt out).
  p.bind_message = version >= 2 && get<bool>(j, "message_bound", w);
  if (p.bits < 1 || p.bits > 64) throw RecordError("record: payload size out of range");
  if (!code_length_valid(p.conv, p.code, p.code_length, p.bits, false) ||
      p.used_coefficients < p.code_length)
    throw RecordError("record: code length does not match the code parameters");
  // The invariant layout's carrier code may be uncoded: the k message bits themselves.
  if (p.layout == Layout::Invariant &&
      (!code_length_valid(p.carrier_conv, p.carrier_code, p.carrier_code_length, p.bits, true) ||
       p.carriers < p.carrier_code_length || p.symmetry_order < 2 || !(p.carrier_amplitude >= 0) ||
       !(p.carrier_share > 0 && p.carrier_share <= 1)))
    throw RecordError(
        "record: the invariant layout's carriers, code, group order, amplitude or share are "
        "invalid");
  return p;
}

}  // namespace

json record_to_json(const Record& r) {
  json j;
  j["format"] = kRecordFormat;
  j["format_version"] = r.format_version;
  j["tool"] = {{"name", "cagemark"}, {"version", r.tool_version}};
  j["key_id"] = r.key_id;
  if (!r.signer_public_key.empty())
    j["identity"] = {{"algorithm", "Ed25519"},
                     {"public_key", r.signer_public_key},
                     {"fingerprint", r.signer_fingerprint}};
  j["asset"] = {{"format", r.asset_format},
                {"input", r.input_path},
                {"input_sha256", r.input_sha256},
                {"output", r.output_path},
                {"output_sha256", r.output_sha256}};
  json cages = json::array();
  for (const CageRecord& c : r.cages) {
    json cj;
    cj["index"] = c.index;
    cj["label"] = c.label;
    cj["where"] = c.where;
    cj["cage"] = cage_to_json(c.original);
    cj["cage_sha256"] = to_hex(cage_hash(c.original));
    cj["normalisation"] = {
        {"center",
         {c.normalisation.center.x(), c.normalisation.center.y(), c.normalisation.center.z()}},
        {"scale", c.normalisation.scale},
        {"definition",
         "normalised = (p - center) * scale; center = bbox center, "
         "scale = 1 / bbox largest side"}};
    cj["watermark"] = plan_to_json(c.plan);
    cj["message_hex"] = bits_to_hex(c.message);
    cj["basis"] = {{"solver", c.basis_solver},
                   {"null_dimension", c.plan.first_column},
                   {"digest",
                    {{"eigenvalues", c.basis_digest.eigenvalues},
                     {"probes", c.basis_digest.probes},
                     {"sha256", c.basis_digest.sha256}}}};
    cj["embed_report"] = c.embed_report.is_null() ? json::object() : c.embed_report;
    cages.push_back(cj);
  }
  j["cages"] = cages;
  if (!r.skipped.empty()) j["skipped"] = r.skipped;
  return j;
}

namespace {

/// RecordError unless the plan's salt is the one the recorded original implies (mark.h).
void check_salt(const CageRecord& c, int version, std::size_t i) {
  (void)version;  // both formats derive the salt alike; format 2 also binds the message (plan)
  const std::string expected = cage_salt(c.original);
  if (c.plan.salt != expected)
    throw RecordError("record field 'cages[" + std::to_string(i) + "].watermark.salt' (" +
                      c.plan.salt + ") is not the digest of the recorded cage (" + expected +
                      "): the keyed tables must derive from the recorded original, so this record "
                      "was forged or edited");
}

void read_identity(const json& j, Record& r) {
  if (!j.contains("identity")) return;
  const json id = get<json>(j, "identity", "");
  if (get<std::string>(id, "algorithm", "identity.") != "Ed25519")
    throw RecordError("record field 'identity.algorithm' is not Ed25519");
  r.signer_public_key = get<std::string>(id, "public_key", "identity.");
  r.signer_fingerprint = get<std::string>(id, "fingerprint", "identity.");
  Bytes raw;
  try {
    raw = hex_decode(r.signer_public_key);
  } catch (const InputError& e) {
    throw RecordError(std::string("record field 'identity.public_key': ") + e.what());
  }
  if (raw.size() != 32 || key_fingerprint(raw) != r.signer_fingerprint)
    throw RecordError("record field 'identity.fingerprint' does not match 'identity.public_key'");
}

/// A signed record's marks bind their message (an unbound one would let its message be chosen
/// after the fact); an unsigned record's may not, and says so.
void check_binding(Record& r) {
  bool unbound = false;
  for (const CageRecord& c : r.cages)
    unbound = unbound || (c.plan.scramble && !c.plan.bind_message);
  if (!unbound) return;
  if (!r.signer_public_key.empty())
    throw RecordError(
        "record field 'watermark.message_bound' is false in a signed record; the record "
        "was edited");
  r.notes.emplace_back(
      "unsigned record: its mark does not bind its message, so a record made after a "
      "suspect could be fitted to it; evidence for a dispute is a signed (embed "
      "--signing-key), timestamped record");
}

}  // namespace

Record record_from_json(const json& j) {
  Record r;
  r.format_version = get<int>(j, "format_version", "");
  if (r.format_version < 1 || r.format_version > kRecordFormatVersion)
    throw RecordError("record format version " + std::to_string(r.format_version) +
                      " is not supported");
  r.tool_version = get<json>(j, "tool", "").value("version", "");
  r.key_id = get<std::string>(j, "key_id", "");
  const json asset = get<json>(j, "asset", "");
  r.asset_format = get<std::string>(asset, "format", "asset.");
  r.input_path = get<std::string>(asset, "input", "asset.");
  r.input_sha256 = get<std::string>(asset, "input_sha256", "asset.");
  r.output_path = get<std::string>(asset, "output", "asset.");
  r.output_sha256 = get<std::string>(asset, "output_sha256", "asset.");
  for (const json& cj : get<json>(j, "cages", "")) {
    CageRecord c;
    c.index = get<std::size_t>(cj, "index", "cages[].");
    c.label = get<std::string>(cj, "label", "cages[].");
    c.where = get<json>(cj, "where", "cages[].");
    c.original = cage_from_json(get<json>(cj, "cage", "cages[]."));
    if (to_hex(cage_hash(c.original)) != get<std::string>(cj, "cage_sha256", "cages[]."))
      throw RecordError("record: the stored cage does not match its hash");
    const json nj = get<json>(cj, "normalisation", "cages[].");
    auto center = get<std::vector<double>>(nj, "center", "normalisation.");
    if (center.size() != 3) throw RecordError("record: normalisation center must have 3 numbers");
    c.normalisation.center = Eigen::Vector3d(center[0], center[1], center[2]);
    c.normalisation.scale = get<double>(nj, "scale", "normalisation.");
    c.plan = plan_from_json(get<json>(cj, "watermark", "cages[]."), r.format_version);
    check_salt(c, r.format_version, r.cages.size());
    try {
      c.message = hex_to_bits(get<std::string>(cj, "message_hex", "cages[]."), c.plan.bits);
    } catch (const UsageError& e) {
      throw RecordError(std::string("record: bad message: ") + e.what());
    }
    const json bj = get<json>(cj, "basis", "cages[].");
    c.basis_solver = get<std::string>(bj, "solver", "basis.");
    const json dj = get<json>(bj, "digest", "basis.");
    c.basis_digest.eigenvalues = get<std::vector<double>>(dj, "eigenvalues", "basis.digest.");
    c.basis_digest.probes = get<std::vector<double>>(dj, "probes", "basis.digest.");
    c.basis_digest.sha256 = get<std::string>(dj, "sha256", "basis.digest.");
    c.embed_report = cj.value("embed_report", json::object());
    r.cages.push_back(std::move(c));
  }
  if (r.cages.empty()) throw RecordError("record lists no cages");
  if (j.contains("skipped")) {
    if (!j["skipped"].is_array()) throw RecordError("record: \"skipped\" must be an array");
    r.skipped = j["skipped"];
  }
  if (r.format_version >= 2) {
    read_identity(j, r);
    check_binding(r);
  } else {
    r.notes.emplace_back(
        "record format 1 (an older cagemark): its scrambler mask is not bound to the "
        "message and it has no signature or trusted time; it verifies as before but is "
        "weak evidence in a dispute (re-mark the original for a format 2 record)");
  }
  return r;
}

namespace {

std::string mac_of(const json& body, const Bytes& key) {
  return to_hex(hmac_sha256(key, kMacLabel + body.dump()));
}

/// The members of a record's root that neither its MAC nor its signature covers.
const std::vector<std::string> kUncoveredMembers = {"mac", "signature", "timestamp"};

Digest imprint_of(const std::string& digest, const std::string& signature) {
  return sha256("cagemark-timestamp-v2\n" + digest + "\n" + signature);
}

/// The refusal of a record text by the bounded scan, as a RecordError.
[[noreturn]] void refuse_scan(const JsonRefusal& r, std::size_t max_depth) {
  using K = JsonRefusal::Kind;
  const std::string at = r.where.empty() ? "" : " (at " + r.where + ")";
  switch (r.kind) {
    case K::Depth:
      throw RecordError("record JSON nests deeper than " + std::to_string(max_depth) +
                        " levels (raise the limit with --max-json-depth)");
    case K::DuplicateKey:
      throw RecordError("record JSON names the key \"" + r.detail.substr(0, 80) +
                        "\" twice in one object" + at +
                        "; a reader could take either value, so the record cannot be trusted");
    case K::Canonical:
      throw RecordError("record JSON is not in a form cagemark writes (its numbers grow past " +
                        std::to_string(r.count) + " bytes when written canonically)");
    case K::Values:
    case K::Syntax:
      break;
  }
  throw RecordError("record is not valid JSON: " + r.detail);
}

/// What the bounded scan of a record gives before anything is built from it: the fields that
/// decide whether to go on and, with `canonical`, the text the MAC covers. Refuses a text over
/// --max-record-bytes before scanning it.
JsonScan scan_record(const std::string& text, std::size_t max_depth, bool canonical) {
  if (text.size() > limits().max_record_bytes)
    throw RecordError("record is " + std::to_string(text.size()) + " bytes, over the limit of " +
                      std::to_string(limits().max_record_bytes) +
                      " (raise it with --max-record-bytes)");
  JsonScanOptions so;
  so.max_depth = max_depth;
  so.canonical = canonical;
  so.canonical_skip_root_keys = kUncoveredMembers;
  so.canonical_prefix = kMacLabel;
  // A record cagemark wrote is its canonical text plus layout; no reformatting makes it much
  // longer (numbers keep their form), so a text growing past this is not one.
  so.max_canonical_bytes = so.canonical_prefix.size() + text.size() + text.size() / 4 + 4096;
  so.capture = {{"format"}, {"format_version"}, {"key_id"}, {"mac", "value"}};
  JsonScan s = scan_json(text, so);
  if (s.refusal) refuse_scan(*s.refusal, max_depth);
  return s;
}

const json* captured(const JsonScan& s, const char* path) {
  const auto it = s.captured.find(path);
  return it == s.captured.end() ? nullptr : &it->second;
}

/// The format and version found by the scan: a cagemark record of a version this build reads.
void check_format(const JsonScan& s) {
  const json* format = captured(s, "format");
  if (!s.root_is_object || !format || !format->is_string() ||
      format->get<std::string>() != kRecordFormat)
    throw RecordError("file is not a cagemark record (no \"format\": \"cagemark-record\")");
  const json* v = captured(s, "format_version");
  if (!v || !v->is_number_integer()) throw RecordError("record has no integer format_version");
  if (!v->is_number_unsigned() || v->get<std::uint64_t>() < 1)
    throw RecordError("record format version " + v->dump() + " is invalid");
  if (v->get<std::uint64_t>() > static_cast<std::uint64_t>(kRecordFormatVersion))
    throw RecordError("record format version " + v->dump() +
                      " is newer than this cagemark supports (" +
                      std::to_string(kRecordFormatVersion) + "); upgrade cagemark");
}

/// The document of a text the scan accepted: linear (no callback), duplicates already refused.
json parse_scanned(const std::string& text) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw RecordError(std::string("record is not valid JSON: ") + e.what());
  }
}

/// The signature and the token, which sit outside the body.
void read_evidence(const json& j, Record& r) {
  r.digest = digest_hex(body_of(j));
  if (j.contains("signature")) {
    const json& s = j["signature"];
    if (!s.is_object() || !s.contains("value") || !s["value"].is_string())
      throw RecordError("record field 'signature' is malformed");
    r.signature = s["value"].get<std::string>();
  }
  if (j.contains("timestamp")) {
    const json& t = j["timestamp"];
    if (!t.is_object() || !t.contains("token") || !t["token"].is_string())
      throw RecordError("record field 'timestamp' is malformed");
    r.timestamp_token = t["token"].get<std::string>();
  }
}

}  // namespace

/// The signed and MAC'd part: everything but the MAC, the signature and the token.
json record_detail::body_of(json j) {
  for (const std::string& k : kUncoveredMembers) j.erase(k);
  return j;
}

std::string record_detail::digest_hex(const json& body) {
  return to_hex(sha256("cagemark-record-v2\n" + body.dump()));
}

std::string record_detail::signed_message(const std::string& digest) {
  return "cagemark-record-signature-v2\n" + digest;
}

/// A record's document without its MAC checked (record check, disputes, timestamps): the
/// same bounded scan first.
json record_detail::parse_document(const std::string& text, std::size_t max_depth) {
  check_format(scan_record(text, max_depth, false));
  return parse_scanned(text);
}

Record record_detail::record_of(const json& j) {
  try {
    Record r = record_from_json(body_of(j));
    read_evidence(j, r);
    return r;
  } catch (const nlohmann::json::exception& e) {
    throw RecordError(std::string("record has a field of the wrong type: ") + e.what());
  }
}

std::string record_detail::timestamp_json_time(const std::string& token_der) {
  try {
    return parse_token(token_der).time;
  } catch (const Error&) {
    return "";
  }
}

std::string read_record_file(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > limits().max_record_bytes)
    throw RecordError("record '" + path + "' is " + std::to_string(size) +
                      " bytes, over the limit of " + std::to_string(limits().max_record_bytes) +
                      " (raise it with --max-record-bytes)");
  try {
    return read_file(path, limits().max_record_bytes);
  } catch (const InputError& e) {
    throw RecordError(std::string("cannot read the record: ") + e.what());
  }
}

Digest record_digest(const Record& r) {
  if (!r.digest.empty()) {
    const Bytes b = hex_decode(r.digest);
    Digest d{};
    std::copy(b.begin(), b.end(), d.begin());
    return d;
  }
  return sha256("cagemark-record-v2\n" + record_to_json(r).dump());
}

Digest timestamp_imprint(const Record& r) {
  return imprint_of(to_hex(record_digest(r)), r.signature);
}

std::string serialize_record(const Record& rec, const Bytes& key, const IdentityKey* signer) {
  Record r = rec;
  if (signer) {
    r.signer_public_key = to_hex(signer->public_bytes().data(), 32);
    r.signer_fingerprint = signer->fingerprint();
  }
  json j = record_to_json(r);
  const std::string mac = mac_of(j, key);
  const std::string digest = digest_hex(j);
  std::string signature = r.signature;
  if (signer) {
    const Bytes sig = signer->sign(signed_message(digest));
    signature = to_hex(sig.data(), sig.size());
  }
  if (!signature.empty()) j["signature"] = {{"algorithm", "Ed25519"}, {"value", signature}};
  if (!r.timestamp_token.empty())
    j["timestamp"] = {{"algorithm", "RFC 3161"},
                      {"token", r.timestamp_token},
                      {"time", timestamp_json_time(base64_decode(r.timestamp_token))}};
  j["mac"] = {{"algorithm", "HMAC-SHA256"}, {"value", mac}};
  return j.dump(1) + "\n";
}

std::string attach_timestamp(const std::string& text, const std::string& token_der) {
  json j = parse_document(text, 64);
  if (j["format_version"].get<int>() < 2)
    throw RecordError(
        "a format 1 record cannot carry a timestamp; re-mark the original with this cagemark");
  const Record r = record_of(j);
  (void)token_from_response(token_der,
                            timestamp_imprint(r));  // RecordError unless over this record
  j["timestamp"] = {{"algorithm", "RFC 3161"},
                    {"token", base64_encode(token_der)},
                    {"time", timestamp_json_time(token_der)}};
  return j.dump(1) + "\n";
}

Record parse_record_unauthenticated(const std::string& text, std::size_t max_depth) {
  return record_of(parse_document(text, max_depth));
}

Record parse_record(const std::string& text, const Bytes& key, std::size_t max_depth) {
  // In order, each step before anything larger is built: the size; one linear scan that
  // checks the syntax, nesting and duplicate keys and writes the canonical text; the format,
  // version and key id; the MAC over that text; only then the document and the record.
  const JsonScan s = scan_record(text, max_depth, true);
  check_format(s);
  const json* kid = captured(s, "key_id");
  const std::string rid = kid && kid->is_string() ? kid->get<std::string>() : "";
  if (!rid.empty() && rid != key_id(key))
    throw ForeignKeyError("record refused: not made with this key, or tampered (its key id is " +
                          rid.substr(0, 64) + ", your key's is " + key_id(key) + ")");
  const json* mac = captured(s, "mac/value");
  if (!mac || !mac->is_string()) throw RecordError("record carries no MAC; it cannot be trusted");
  const std::string expected = to_hex(hmac_sha256(key, s.canonical.data(), s.canonical.size()));
  if (!equal_constant_time(mac->get<std::string>(), expected))
    throw RecordError("record MAC does not match: the record was modified after it was written");
  return record_of(parse_scanned(text));
}

}  // namespace cagemark
