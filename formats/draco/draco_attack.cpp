// The attack goes through the same code as a real Draco pipeline would: build the mesh as
// Draco's OBJ loader does (a point per corner, then duplicates merged), encode, decode.
#include "formats/draco/draco_attack.h"

#include "core/error.h"
#include "formats/draco/draco_codec.h"

namespace cagemark {

DracoRoundTrip draco_roundtrip(const Topology& t, const Positions& p, int position_bits) {
  if (position_bits < 1 || position_bits > 30)
    throw UsageError("--draco takes position quantisation bits 1..30, got " +
                     std::to_string(position_bits));
  if (static_cast<std::size_t>(p.rows()) != t.num_vertices)
    throw InputError("draco attack: " + std::to_string(p.rows()) + " positions for " +
                     std::to_string(t.num_vertices) + " vertices");
  std::vector<std::array<std::uint32_t, 3>> tris;
  std::size_t off = 0;
  for (std::uint32_t n : t.face_sizes) {
    for (std::uint32_t j = 0; j + 2 < n; ++j)
      tris.push_back(
          {t.face_vertices[off], t.face_vertices[off + j + 1], t.face_vertices[off + j + 2]});
    off += n;
  }
  if (tris.empty()) throw InputError("draco attack: the mesh has no faces");
  std::unique_ptr<draco::Mesh> mesh = detail::make_draco_mesh(p, tris);
  detail::DracoSettings s;
  s.edgebreaker = true;
  const std::string stream = detail::encode_draco_mesh(*mesh, s, position_bits);
  std::unique_ptr<draco::Mesh> back =
      detail::decode_draco_mesh(stream, "the Draco attack's stream");
  DracoRoundTrip r;
  r.positions = detail::draco_point_positions(*back);
  r.topology.num_vertices = back->num_points();
  for (draco::FaceIndex f(0); f < back->num_faces(); ++f) {
    r.topology.face_sizes.push_back(3);
    for (int c = 0; c < 3; ++c) r.topology.face_vertices.push_back(back->face(f)[c].value());
  }
  return r;
}

}  // namespace cagemark
