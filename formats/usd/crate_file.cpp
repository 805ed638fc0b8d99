// The structural sections of a crate layer (crate_file.h describes the layout). Every count is
// checked against the bytes that could back it before anything is allocated for it.
#include "formats/usd/crate_file.h"

#include <algorithm>
#include <cstring>

#include "core/error.h"
#include "core/limits.h"

namespace cagemark::usd::crate {

namespace {

constexpr std::uint32_t kNoIndex = ~std::uint32_t(0);
constexpr std::uint64_t kMaxSections = 64;  // six are known; a real file has no more than a few

const Section& section(const CrateFile& f, const char* name) {
  for (const Section& s : f.sections)
    if (s.name == name) return s;
  f.fail(std::string("the table of contents has no ") + name + " section");
}

void read_bootstrap(CrateFile& f) {
  if (f.bytes.size() < kBootstrapBytes || f.bytes.compare(0, 8, "PXR-USDC") != 0)
    f.fail("not a USD crate layer: it does not start with the 88-byte 'PXR-USDC' header");
  f.major = static_cast<unsigned char>(f.bytes[8]);
  f.minor = static_cast<unsigned char>(f.bytes[9]);
  f.patch = static_cast<unsigned char>(f.bytes[10]);
  if (f.major != 0 || f.minor < kMinMinor || f.minor > kMaxMinor)
    f.fail("crate version " + f.version_string() + " is not read by cagemark (it reads 0." +
           std::to_string(kMinMinor) + ".0 to 0." + std::to_string(kMaxMinor) +
           ".x); re-save the layer with a USD release that writes one of those, e.g. "
           "`usdcat in.usd -o out.usdc`");
  Cursor c = f.at(16, "table of contents offset");
  const std::uint64_t toc = c.u64("table of contents offset");
  c.seek(toc, "table of contents");
  const std::uint64_t n = c.u64("section count");
  if (n > kMaxSections || n * 32 > c.left())
    c.fail("the table of contents declares " + std::to_string(n) + " sections; " +
           std::to_string(c.left() / 32) + " fit in the file");
  for (std::uint64_t k = 0; k < n; ++k) {
    Section s;
    const std::string_view name = c.take(16, "section name");
    s.name = std::string(name.substr(0, std::min<std::size_t>(name.find('\0'), 15)));
    s.start = c.u64("section start");
    s.size = c.u64("section size");
    if (s.start > f.bytes.size() || s.size > f.bytes.size() - s.start)
      c.fail("section " + s.name + " claims bytes " + std::to_string(s.start) + " + " +
             std::to_string(s.size) + ", past the end of the " + std::to_string(f.bytes.size()) +
             "-byte file");
    f.sections.push_back(std::move(s));
  }
}

/// A cursor over one section (reads past its end fail).
Cursor section_cursor(const CrateFile& f, const char* name) {
  const Section& s = section(f, name);
  return Cursor(f.bytes.substr(0, s.start + s.size), s.start, &f.label);
}

constexpr std::size_t kMaxPathChars = 16384;  // a deeper path is a hostile chain, not a scene

/// A count read from a section. Compressed tables code an entry in as little as 2 bits, which
/// LZ4 may shrink 255 times: more entries than that cannot be there. The table's memory
/// (`entry_bytes` each) must also fit --max-buffer-bytes.
std::uint64_t read_count(Cursor& c, std::size_t entry_bytes, const char* what) {
  const std::uint64_t n = c.u64(what);
  if (n > UINT32_MAX || n > static_cast<std::uint64_t>(c.left()) * 1024 + 64)
    c.fail(std::string(what) + " is " + std::to_string(n) + ", more than the section's " +
           std::to_string(c.left()) + " bytes can hold");
  check_buffer_limit(c.label() + ": " + what, static_cast<std::size_t>(n) * entry_bytes);
  return n;
}

void read_tokens(CrateFile& f) {
  Cursor c = section_cursor(f, "TOKENS");
  const std::uint64_t n = read_count(c, 48, "token count");
  const std::uint64_t raw = c.u64("token bytes");
  const std::uint64_t packed = c.u64("compressed token bytes");
  const std::string_view z = c.take(packed, "compressed tokens");
  if (n > raw)
    c.fail(std::to_string(n) + " tokens cannot fit in " + std::to_string(raw) + " bytes");
  const std::string text = lz4_decompress(z, static_cast<std::size_t>(raw), c, "tokens");
  f.tokens.reserve(static_cast<std::size_t>(n));
  std::size_t at = 0;
  for (std::uint64_t k = 0; k < n; ++k) {
    const std::size_t end = text.find('\0', at);
    if (end == std::string::npos)
      c.fail("token " + std::to_string(k) + " of " + std::to_string(n) +
             " runs past the token data");
    f.tokens.emplace_back(text, at, end - at);
    at = end + 1;
  }
}

void read_strings(CrateFile& f) {
  Cursor c = section_cursor(f, "STRINGS");
  const std::uint64_t n = c.u64("string count");
  if (n > c.left() / 4)
    c.fail("string count " + std::to_string(n) + " does not fit in the section");
  for (std::uint64_t k = 0; k < n; ++k) {
    const std::uint32_t t = c.u32("string");
    if (t >= f.tokens.size())
      c.fail("string " + std::to_string(k) + " names token " + std::to_string(t) +
             ", which does not exist");
    f.strings.push_back(t);
  }
}

void read_fields(CrateFile& f) {
  Cursor c = section_cursor(f, "FIELDS");
  const std::uint64_t n = read_count(c, 16, "field count");
  const std::vector<std::uint32_t> names = read_compressed_ints32(c, n, "field names");
  const std::uint64_t packed = c.u64("field values size");
  const std::string reps = lz4_decompress(c.take(packed, "field values"), n * 8, c, "field values");
  f.fields.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (names[k] >= f.tokens.size())
      c.fail("field " + std::to_string(k) + " names token " + std::to_string(names[k]) +
             ", which does not exist");
    f.fields[k].token = names[k];
    std::memcpy(&f.fields[k].rep.data, reps.data() + 8 * k, 8);
  }
}

void read_fieldsets(CrateFile& f) {
  Cursor c = section_cursor(f, "FIELDSETS");
  const std::uint64_t n = read_count(c, 4, "field set entries");
  f.fieldsets = read_compressed_ints32(c, n, "field sets");
  for (std::uint32_t v : f.fieldsets)
    if (v != kNoIndex && v >= f.fields.size())
      c.fail("a field set names field " + std::to_string(v) + ", which does not exist");
  if (!f.fieldsets.empty() && f.fieldsets.back() != kNoIndex)
    c.fail("the last field set is not terminated");
}

std::string child_path(const std::string& parent, const std::string& element, bool property) {
  if (property) return parent + "." + element;
  if (!element.empty() && element[0] == '{') return parent + element;  // a variant selection
  return parent == "/" ? "/" + element : parent + "/" + element;
}

/// The path tree: from each entry the next one is its first child (jump -1 or > 0) or its
/// next sibling (jump 0); a positive jump also gives the sibling's index. Walked with an
/// explicit stack (no recursion on hostile depth), every entry at most once.
void build_paths(CrateFile& f, const std::vector<std::uint32_t>& index,
                 const std::vector<std::uint32_t>& element,
                 const std::vector<std::uint32_t>& jump_bits, const Cursor& c) {
  constexpr std::size_t kNone = ~std::size_t(0);
  const std::size_t n = index.size();
  std::vector<bool> seen(n, false);
  struct Todo {
    std::size_t at, parent;
  };  // parent: index into f.paths, kNone for the root
  std::vector<Todo> todo;
  if (n) todo.push_back({0, kNone});
  std::size_t chars = 0;
  while (!todo.empty()) {
    const Todo t = todo.back();
    todo.pop_back();
    std::size_t parent = t.parent;
    for (std::size_t i = t.at;; ++i) {
      if (i >= n || seen[i])
        c.fail("the path tree is malformed (entry " + std::to_string(i) +
               " is out of range or reached twice)");
      seen[i] = true;
      if (index[i] >= f.paths.size())
        c.fail("path entry " + std::to_string(i) + " has index " + std::to_string(index[i]) +
               " past the path count");
      if (!f.paths[index[i]].empty())
        c.fail("path index " + std::to_string(index[i]) + " is coded twice");
      std::string here;
      if (parent == kNone) {
        here = "/";
      } else {
        const auto e = static_cast<std::int32_t>(element[i]);
        const std::uint64_t tok = e < 0 ? static_cast<std::uint64_t>(-static_cast<std::int64_t>(e))
                                        : static_cast<std::uint64_t>(e);
        here = child_path(f.paths[parent], f.token(tok, "path element"), e < 0);
      }
      if (here.size() > kMaxPathChars)
        c.fail("a path is longer than " + std::to_string(kMaxPathChars) + " characters");
      chars += here.size();
      check_buffer_limit(c.label() + ": path names", chars);
      f.paths[index[i]] = std::move(here);
      const auto jump = static_cast<std::int32_t>(jump_bits[i]);
      const bool child = jump > 0 || jump == -1, sibling = jump >= 0;
      if (child && sibling) {
        if (static_cast<std::uint64_t>(jump) >= n - i)
          c.fail("a path sibling jump leaves the path table");
        todo.push_back({i + static_cast<std::size_t>(jump), parent});
      }
      if (child) parent = index[i];
      if (!child && !sibling) break;
    }
  }
}

void read_paths(CrateFile& f) {
  Cursor c = section_cursor(f, "PATHS");
  const std::uint64_t total = read_count(c, 64, "path count");
  const std::uint64_t n = read_count(c, 12, "encoded path count");
  // Every path but the empty one is encoded.
  if (n > total || total > n + 1)
    c.fail(std::to_string(n) + " encoded paths for a table of " + std::to_string(total));
  f.paths.assign(static_cast<std::size_t>(total), std::string());
  const auto index = read_compressed_ints32(c, n, "path indices");
  const auto element = read_compressed_ints32(c, n, "path elements");
  const auto jumps = read_compressed_ints32(c, n, "path jumps");
  build_paths(f, index, element, jumps, c);
}

void read_specs(CrateFile& f) {
  Cursor c = section_cursor(f, "SPECS");
  const std::uint64_t n = read_count(c, 12, "spec count");
  const auto path = read_compressed_ints32(c, n, "spec paths");
  const auto fset = read_compressed_ints32(c, n, "spec field sets");
  const auto type = read_compressed_ints32(c, n, "spec types");
  f.specs.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (path[k] >= f.paths.size() || f.paths[path[k]].empty())
      c.fail("spec " + std::to_string(k) + " has no valid path");
    if (fset[k] >= f.fieldsets.size())
      c.fail("spec " + std::to_string(k) + " names field set " + std::to_string(fset[k]) +
             " past the field set table");
    if (type[k] > static_cast<std::uint32_t>(SpecType::VariantSet))
      c.fail("spec " + std::to_string(k) + " has the unknown spec type " + std::to_string(type[k]));
    f.specs[k] = {path[k], fset[k], static_cast<SpecType>(type[k])};
  }
}

}  // namespace

std::string CrateFile::version_string() const {
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(patch);
}

const std::string& CrateFile::token(std::uint64_t i, const char* what) const {
  if (i >= tokens.size())
    fail(std::string(what) + " names token " + std::to_string(i) + ", which does not exist");
  return tokens[static_cast<std::size_t>(i)];
}

const std::string& CrateFile::string_at(std::uint64_t i, const char* what) const {
  if (i >= strings.size())
    fail(std::string(what) + " names string " + std::to_string(i) + ", which does not exist");
  return tokens[strings[static_cast<std::size_t>(i)]];
}

const std::string& CrateFile::path(std::uint64_t i, const char* what) const {
  if (i >= paths.size() || paths[static_cast<std::size_t>(i)].empty())
    fail(std::string(what) + " names path " + std::to_string(i) + ", which does not exist");
  return paths[static_cast<std::size_t>(i)];
}

std::vector<std::pair<std::string, ValueRep>> CrateFile::spec_fields(const Spec& s) const {
  std::vector<std::pair<std::string, ValueRep>> out;
  for (std::size_t k = s.fieldset; k < fieldsets.size() && fieldsets[k] != kNoIndex; ++k)
    out.emplace_back(tokens[fields[fieldsets[k]].token], fields[fieldsets[k]].rep);
  return out;
}

Cursor CrateFile::at(std::uint64_t offset, const char* what) const {
  Cursor c(bytes, 0, &label);
  c.seek(offset, what);
  return c;
}

void CrateFile::fail(const std::string& what) const { throw InputError(label + ": " + what); }

CrateFile read_crate_structure(std::string_view bytes, const std::string& name) {
  CrateFile f;
  f.bytes = bytes;
  f.label = name + " (USD crate)";
  read_bootstrap(f);
  read_tokens(f);
  read_strings(f);
  read_fields(f);
  read_fieldsets(f);
  read_paths(f);
  read_specs(f);
  return f;
}

}  // namespace cagemark::usd::crate
