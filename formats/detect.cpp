// Format detection: the extension proposes, the first bytes decide. Magic wins over a lying
// extension because the parsers would otherwise refuse a perfectly good file.
#include <algorithm>
#include <cctype>
#include <filesystem>

#include "core/error.h"
#include "formats/cage_io.h"
#include "formats/ply/ply.h"
#include "formats/text/text_scan.h"

namespace cagemark {

namespace {

enum class Sniff { Unknown, Obj, Off, Ply, Glb, GltfJson, Draco, Usda, Usdc };

const char* sniff_name(Sniff s) {
  switch (s) {
    case Sniff::Glb:
      return "binary glTF (GLB)";
    case Sniff::GltfJson:
      return "glTF (JSON)";
    case Sniff::Draco:
      return "Draco (.drc)";
    case Sniff::Usda:
      return "USD ASCII (.usda)";
    case Sniff::Usdc:
      return "USD crate (.usdc)";
    default:
      return "?";
  }
}

bool is_off_keyword(std::string_view k) {
  // [ST][C][N][4][n]OFF: recognised here even when the reader will refuse the variant.
  if (k.size() < 3 || k.substr(k.size() - 3) != "OFF") return false;
  return std::all_of(k.begin(), k.end() - 3, [](char c) {
    return c == 'S' || c == 'T' || c == 'C' || c == 'N' || c == '4' || c == 'n';
  });
}

bool is_obj_statement(std::string_view k) {
  static const char* kw[] = {"v", "vn",     "vt",     "vp", "f", "g", "o",
                             "s", "usemtl", "mtllib", "t",  "l", "p"};
  return std::any_of(std::begin(kw), std::end(kw), [&](const char* w) { return k == w; });
}

Sniff sniff(std::string_view b) {
  if (detail::has_ply_magic(b)) return Sniff::Ply;
  if (b.substr(0, 4) == "glTF") return Sniff::Glb;
  if (b.substr(0, 5) == "DRACO") return Sniff::Draco;
  if (b.substr(0, 5) == "#usda") return Sniff::Usda;
  if (b.substr(0, 8) == "PXR-USDC") return Sniff::Usdc;
  b.remove_prefix(detail::bom_length(b));
  const std::size_t first = b.find_first_not_of(" \t\r\n");
  if (first != std::string_view::npos && b[first] == '{' &&
      b.substr(0, 4096).find("\"asset\"") != std::string_view::npos)
    return Sniff::GltfJson;
  detail::LineReader reader(b);
  detail::Line line;
  std::vector<detail::Token> tok;
  for (int n = 0; n < 256 && reader.next(line); ++n) {
    if (detail::find_binary_byte(line.text) != std::string_view::npos) return Sniff::Unknown;
    detail::split_tokens(line, tok);
    if (tok.empty() || tok[0].text[0] == '#') continue;
    if (is_off_keyword(tok[0].text)) return Sniff::Off;
    if (is_obj_statement(tok[0].text)) return Sniff::Obj;
    return Sniff::Unknown;
  }
  return Sniff::Unknown;
}

}  // namespace

CageFormat format_from_path(const std::string& path, const std::string& bytes_prefix) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  std::optional<CageFormat> by_ext;
  if (ext == ".obj") by_ext = CageFormat::Obj;
  if (ext == ".off") by_ext = CageFormat::Off;
  if (ext == ".ply") by_ext = CageFormat::Ply;

  const Sniff s = sniff(bytes_prefix);
  switch (s) {
    case Sniff::Ply:
      return CageFormat::Ply;
    case Sniff::Off:
      return CageFormat::Off;
    case Sniff::Obj:
      return CageFormat::Obj;
    case Sniff::Glb:
    case Sniff::GltfJson:
    case Sniff::Draco:
    case Sniff::Usda:
    case Sniff::Usdc:
      throw InputError("'" + path + "' is a " + sniff_name(s) +
                       " file by its content; this build reads cages from " +
                       supported_extensions() + " files only");
    case Sniff::Unknown:
      break;
  }
  if (by_ext) return *by_ext;  // its parser says what is wrong with the content
  throw UsageError("cannot tell the format of '" + path + "': the extension '" + ext +
                   "' is not one of " + supported_extensions() +
                   " and the content starts with no known magic; use a supported file");
}

}  // namespace cagemark
