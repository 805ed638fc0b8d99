// Dispatch between the per-format readers/writers, and the validation every parsed cage passes.
#include "formats/cage_io.h"

#include <filesystem>

#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "formats/parsed_cage.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

// validate_cage accepts vertices that no face uses; a cage cannot have them (they carry no
// subdivision surface and make the Laplacian singular beyond its constant null space), and
// OpenSubdiv's own non-manifold suite (catmark_nonman_bareverts) exercises exactly that case.
void check_no_isolated_vertices(const Cage& cage) {
  std::vector<bool> used(cage.num_vertices(), false);
  for (auto v : cage.topology.face_vertices) used[v] = true;
  for (std::size_t v = 0; v < used.size(); ++v)
    if (!used[v])
      throw InputError(
          "cage is non-manifold: vertex " + std::to_string(v) +
          " belongs to no face (an isolated vertex); every cage vertex must be on a face");
}

}  // namespace

const char* format_name(CageFormat f) {
  switch (f) {
    case CageFormat::Obj:
      return "OBJ";
    case CageFormat::Off:
      return "OFF";
    case CageFormat::Ply:
      return "PLY";
  }
  return "?";
}

const char* supported_extensions() { return ".obj, .off, .ply"; }

bool format_keeps_tags(CageFormat f) { return f == CageFormat::Obj; }

CageDocument parse_cage(const std::string& bytes, CageFormat format, const std::string& name) {
  detail::ParsedCage parsed;
  switch (format) {
    case CageFormat::Obj:
      parsed = detail::parse_obj(bytes, name);
      break;
    case CageFormat::Off:
      parsed = detail::parse_off(bytes, name);
      break;
    case CageFormat::Ply:
      parsed = detail::parse_ply(bytes, name);
      break;
  }
  if (parsed.slots.size() != 3 * parsed.cage.num_vertices())
    throw InternalError("formats: reader produced " + std::to_string(parsed.slots.size()) +
                        " coordinate slots for " + std::to_string(parsed.cage.num_vertices()) +
                        " vertices");
  try {
    validate_polygon_cage(parsed.cage);
    check_no_isolated_vertices(parsed.cage);
  } catch (const InputError& e) {
    // validate_cage names faces and vertices; add which file they belong to.
    throw InputError((name.empty() ? std::string("<unnamed>") : name) + " (" + format_name(format) +
                     "): " + e.what());
  }
  CageDocument doc;
  doc.cage = std::move(parsed.cage);
  doc.format = format;
  doc.source = bytes;
  doc.scheme_from_name = parsed.scheme_from_name;
  doc.slots_ = std::move(parsed.slots);
  return doc;
}

CageDocument read_cage(const std::string& path) {
  const std::string bytes = read_file(path, limits().max_file_bytes);
  const CageFormat format = format_from_path(path, bytes.substr(0, 4096));
  return parse_cage(bytes, format, std::filesystem::path(path).stem().string());
}

std::string serialize_cage(const Cage& cage, CageFormat format, const SerializeOptions& options) {
  // Writers index faces and rows directly; an inconsistent cage must not reach them.
  validate_polygon_cage(cage);
  switch (format) {
    case CageFormat::Obj:
      return detail::write_obj(cage);
    case CageFormat::Off:
      return detail::write_off(cage);
    case CageFormat::Ply:
      return detail::write_ply(cage, options.ply_binary);
  }
  throw InternalError("serialize_cage: unknown format");
}

}  // namespace cagemark
