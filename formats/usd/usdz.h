#pragma once
/// \file usdz.h
/// USDZ packages: a zip archive of stored (uncompressed, unencrypted) members whose data start
/// at multiples of 64 bytes, the first member a USD layer. Read: the central directory and
/// each local header, cross-checked (names, sizes, CRC-32), no zip64, no data descriptors, at
/// most kMaxMembers members. Write: the members in their order, each local header as it was
/// but for its CRC and sizes, its data padded to 64 bytes with an extra field (id 0x1986, as
/// USD's own writer pads) only where an earlier member changed length; the central directory
/// likewise. A member whose bytes are unchanged is written byte-identical.
///
/// As an asset: every USD layer member (.usda, .usdc, .usd) is read, its meshes judged by its
/// own format's rules; meshes are labelled "<member>:<prim path>" (where = {"member",
/// "prim_path"}). Writing a .usdz gives the package with the marked layers rewritten in place.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "formats/asset.h"

namespace cagemark {

constexpr std::size_t kMaxZipMembers = 65535;

/// One member of a zip archive.
struct ZipMember {
  std::string name;
  std::size_t local_offset = 0;  ///< local header
  std::size_t data_offset = 0;
  std::size_t size = 0;
  std::uint32_t crc = 0;
  std::string local_header;   ///< the 30 fixed bytes + name + extra, as read
  std::string central_entry;  ///< the central directory entry (46 bytes + name + extra + comment)
};

struct ZipArchive {
  std::string bytes;
  std::vector<ZipMember> members;  ///< in central directory order
  std::string end_comment;
  std::string data(const ZipMember& m) const { return bytes.substr(m.data_offset, m.size); }
};

/// Parses a stored zip (InputError naming the member and what is wrong).
ZipArchive read_zip(const std::string& bytes, const std::string& name);

/// The archive with member i's data replaced by contents[i] (same count and order).
std::string write_zip(const ZipArchive& zip, const std::vector<std::string>& contents);

/// CRC-32 (ISO-HDLC, as zip uses).
std::uint32_t crc32(const std::string& bytes);

std::unique_ptr<Asset> read_usdz_asset(const std::string& bytes, const std::string& path);

}  // namespace cagemark
