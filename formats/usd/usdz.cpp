// USDZ packages as stored zip archives (usdz.h): read with every offset and size checked,
// written with the members' order, alignment and untouched bytes kept.
#include "formats/usd/usdz.h"

#include <array>
#include <cstring>

#include "core/error.h"
#include "core/limits.h"

namespace cagemark {

namespace {

constexpr std::uint32_t kLocalSig = 0x04034b50, kCentralSig = 0x02014b50, kEndSig = 0x06054b50;
constexpr std::size_t kLocalFixed = 30, kCentralFixed = 46, kEndFixed = 22;
constexpr std::size_t kAlign = 64;            // USDZ: member data start at multiples of 64 bytes
constexpr std::uint16_t kPaddingId = 0x1986;  // the extra field USD's writer pads with

std::uint16_t le16(const std::string& b, std::size_t o) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(b[o]) |
                                    (static_cast<unsigned char>(b[o + 1]) << 8));
}
std::uint32_t le32(const std::string& b, std::size_t o) {
  return static_cast<std::uint32_t>(le16(b, o)) |
         (static_cast<std::uint32_t>(le16(b, o + 2)) << 16);
}
void put16(std::string& b, std::size_t o, std::uint32_t v) {
  b[o] = static_cast<char>(v & 0xff);
  b[o + 1] = static_cast<char>((v >> 8) & 0xff);
}
void put32(std::string& b, std::size_t o, std::uint32_t v) {
  put16(b, o, v & 0xffff);
  put16(b, o + 2, v >> 16);
}
void append16(std::string& b, std::uint32_t v) {
  b.append(2, '\0');
  put16(b, b.size() - 2, v);
}
void append32(std::string& b, std::uint32_t v) {
  b.append(4, '\0');
  put32(b, b.size() - 4, v);
}

struct Fail {
  const std::string& label;
  [[noreturn]] void operator()(const std::string& what) const {
    throw InputError(label + ": " + what);
  }
};

std::size_t find_end_record(const std::string& b, const Fail& fail) {
  if (b.size() < kEndFixed) fail("too short for a zip archive");
  const std::size_t lowest = b.size() >= kEndFixed + 0xffff ? b.size() - kEndFixed - 0xffff : 0;
  for (std::size_t o = b.size() - kEndFixed + 1; o-- > lowest;)
    if (le32(b, o) == kEndSig && o + kEndFixed + le16(b, o + 20) == b.size()) return o;
  fail("no zip end-of-central-directory record (not a zip archive, or cut short)");
}

ZipMember read_member(const std::string& b, std::size_t& at, std::size_t cd_end, const Fail& fail) {
  if (at + kCentralFixed > cd_end || le32(b, at) != kCentralSig)
    fail("a central directory entry is damaged");
  const std::size_t n = le16(b, at + 28), e = le16(b, at + 30), c = le16(b, at + 32);
  if (at + kCentralFixed + n + e + c > cd_end)
    fail("a central directory entry runs past the directory");
  ZipMember m;
  m.name = b.substr(at + kCentralFixed, n);
  m.central_entry = b.substr(at, kCentralFixed + n + e + c);
  at += m.central_entry.size();
  const std::string who = "member '" + m.name + "'";
  const std::uint16_t flags = le16(m.central_entry, 8), method = le16(m.central_entry, 10);
  if (flags & 1u) fail(who + " is encrypted; USDZ members are not");
  if (flags & 8u)
    fail(who +
         " uses a data descriptor; USDZ packages are written without (re-package with usdzip)");
  if (method != 0)
    fail(who + " is compressed (method " + std::to_string(method) + "); USDZ members are stored");
  m.crc = le32(m.central_entry, 16);
  const std::uint32_t csize = le32(m.central_entry, 20), usize = le32(m.central_entry, 24);
  m.local_offset = le32(m.central_entry, 42);
  if (csize == 0xffffffffu || m.local_offset == 0xffffffffu)
    fail(who + " needs zip64, which USDZ packages do not use");
  if (csize != usize) fail(who + " is stored with different compressed and uncompressed sizes");
  m.size = csize;
  const std::size_t lo = m.local_offset;
  if (lo + kLocalFixed > b.size() || le32(b, lo) != kLocalSig)
    fail(who + ": no local header at offset " + std::to_string(lo));
  const std::size_t ln = le16(b, lo + 26), le = le16(b, lo + 28);
  if (lo + kLocalFixed + ln + le > b.size() || b.compare(lo + kLocalFixed, ln, m.name) != 0)
    fail(who + ": the local header does not name it");
  if (le16(b, lo + 8) != 0 || le32(b, lo + 18) != csize || le32(b, lo + 22) != usize ||
      le32(b, lo + 14) != m.crc)
    fail(who + ": the local header disagrees with the central directory (method, sizes or CRC)");
  m.local_header = b.substr(lo, kLocalFixed + ln + le);
  m.data_offset = lo + m.local_header.size();
  if (m.data_offset > b.size() || m.size > b.size() - m.data_offset)
    fail(who + ": its data run past the end of the archive");
  return m;
}

/// The local header for data starting after `at` + header: CRC and size set, padded to kAlign.
std::string local_header_at(const ZipMember& m, std::size_t at, std::uint32_t crc,
                            std::uint32_t size) {
  std::string h = m.local_header;
  put32(h, 14, crc);
  put32(h, 18, size);
  put32(h, 22, size);
  if ((at + h.size()) % kAlign == 0) return h;
  // Keep the other extra fields, drop an old padding field, pad anew.
  const std::size_t n = le16(h, 26);
  const std::string extra = h.substr(kLocalFixed + n);
  std::string kept;
  for (std::size_t o = 0; o + 4 <= extra.size();) {
    const std::size_t len = le16(extra, o + 2);
    if (o + 4 + len > extra.size()) break;
    if (le16(extra, o) != kPaddingId) kept += extra.substr(o, 4 + len);
    o += 4 + len;
  }
  std::size_t pad = (kAlign - (at + kLocalFixed + n + kept.size()) % kAlign) % kAlign;
  if (pad != 0 && pad < 4) pad += kAlign;
  if (pad) {
    append16(kept, kPaddingId);
    append16(kept, static_cast<std::uint32_t>(pad - 4));
    kept.append(pad - 4, '\0');
  }
  if (kept.size() > 0xffff)
    throw UsageError("member '" + m.name +
                     "': its extra fields leave no room for USDZ's alignment padding");
  h.resize(kLocalFixed + n);
  put16(h, 28, static_cast<std::uint32_t>(kept.size()));
  return h + kept;
}

}  // namespace

std::uint32_t crc32(const std::string& bytes) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xffffffffu;
  for (unsigned char ch : bytes) c = table[(c ^ ch) & 0xffu] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

ZipArchive read_zip(const std::string& bytes, const std::string& name) {
  const std::string label = name + " (USDZ)";
  const Fail fail{label};
  ZipArchive z;
  z.bytes = bytes;
  const std::size_t end = find_end_record(bytes, fail);
  const std::size_t total = le16(bytes, end + 10), cd_size = le32(bytes, end + 12),
                    cd_at = le32(bytes, end + 16);
  if (le16(bytes, end + 4) != 0 || le16(bytes, end + 6) != 0 || le16(bytes, end + 8) != total)
    fail("a multi-disk zip archive, which USDZ packages are not");
  if (total == 0xffff || cd_at == 0xffffffffu) fail("a zip64 archive, which USDZ packages are not");
  if (cd_at > end || cd_size > end - cd_at) fail("the central directory lies outside the archive");
  z.end_comment = bytes.substr(end + kEndFixed);
  std::size_t at = cd_at;
  for (std::size_t k = 0; k < total; ++k) {
    ZipMember m = read_member(bytes, at, cd_at + cd_size, fail);
    if (m.data_offset + m.size > cd_at)
      fail("member '" + m.name + "' overlaps the central directory");
    if (crc32(z.data(m)) != m.crc)
      fail("member '" + m.name + "' fails its CRC-32 check (the package is damaged)");
    z.members.push_back(std::move(m));
  }
  if (z.members.empty()) fail("the package has no members; a USDZ starts with a USD layer");
  return z;
}

std::string write_zip(const ZipArchive& zip, const std::vector<std::string>& contents) {
  if (contents.size() != zip.members.size())
    throw InternalError("write_zip: one content per member is needed");
  std::string out, central;
  for (std::size_t i = 0; i < zip.members.size(); ++i) {
    const ZipMember& m = zip.members[i];
    const std::string& data = contents[i];
    if (data.size() >= 0xffffffffu) throw UsageError("member '" + m.name + "' would need zip64");
    const std::uint32_t crc = data.size() == m.size && data == zip.data(m) ? m.crc : crc32(data);
    const std::size_t at = out.size();
    out += local_header_at(m, at, crc, static_cast<std::uint32_t>(data.size()));
    out += data;
    std::string c = m.central_entry;
    put32(c, 16, crc);
    put32(c, 20, static_cast<std::uint32_t>(data.size()));
    put32(c, 24, static_cast<std::uint32_t>(data.size()));
    put32(c, 42, static_cast<std::uint32_t>(at));
    central += c;
  }
  const std::size_t cd_at = out.size();
  out += central;
  append32(out, kEndSig);
  append16(out, 0);
  append16(out, 0);
  append16(out, static_cast<std::uint32_t>(zip.members.size()));
  append16(out, static_cast<std::uint32_t>(zip.members.size()));
  append32(out, static_cast<std::uint32_t>(central.size()));
  append32(out, static_cast<std::uint32_t>(cd_at));
  append16(out, static_cast<std::uint32_t>(zip.end_comment.size()));
  out += zip.end_comment;
  return out;
}

}  // namespace cagemark
