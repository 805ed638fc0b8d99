// Draco decode / encode behind one small interface. Re-encoding reuses the input stream's own
// settings (method, per-attribute quantisation) so that a mark written into a Draco asset goes
// out "as the pipeline made it"; the bits are read back by a second decode that skips the
// attribute transforms, because a normal decode dequantises and forgets them.
#include "formats/draco/draco_codec.h"

#include <draco/attributes/attribute_octahedron_transform.h>
#include <draco/attributes/attribute_quantization_transform.h>
#include <draco/compression/expert_encode.h>
#include <draco/compression/point_cloud/point_cloud_decoder.h>
#include <draco/core/varint_decoding.h>
#include <draco/metadata/geometry_metadata.h>
#include <draco/metadata/metadata_decoder.h>

#include <cstdint>
#include <cstring>

#include "core/error.h"
#include "core/limits.h"

namespace cagemark::detail {

namespace {

void init_buffer(draco::DecoderBuffer& buf, std::string_view bytes) {
  buf.Init(bytes.data(), bytes.size());
}

/// The vertex and face counts a Draco mesh stream declares in its connectivity header, checked
/// against --max-vertices / --max-faces BEFORE decoding: a small stream can declare (and a
/// valid one decode to) far more than the limits allow — a decompression bomb: a 300 KB
/// edgebreaker grid decodes to 1.4M vertices — and Draco allocates for the declared counts
/// before it finds anything wrong. Layout (Draco's decoders): 11-byte header, geometry
/// metadata when flagged (bitstream >= 1.3), then sequential: faces, points; edgebreaker: a
/// traversal byte, [new vertices, u32, < 2.2], vertices, faces — varints from 2.2 (edgebreaker
/// 2.0), u32 before. Anything unreadable is left to Draco's own decode (which reports it).
void check_declared_counts(std::string_view bytes, const std::string& what) {
  draco::DecoderBuffer buf;
  init_buffer(buf, bytes);
  draco::DracoHeader h;
  if (!draco::PointCloudDecoder::DecodeHeader(&buf, &h).ok()) return;
  if (h.encoder_type != draco::TRIANGULAR_MESH) return;
  const std::uint16_t version = DRACO_BITSTREAM_VERSION(h.version_major, h.version_minor);
  if (version >= DRACO_BITSTREAM_VERSION(1, 3) && (h.flags & METADATA_FLAG_MASK)) {
    draco::GeometryMetadata metadata;
    if (!draco::MetadataDecoder().DecodeGeometryMetadata(&buf, &metadata)) return;
  }
  auto count = [&](bool varint, std::uint32_t* n) {
    return varint ? draco::DecodeVarint(n, &buf) : buf.Decode(n);
  };
  std::uint32_t vertices = 0, faces = 0;
  if (h.encoder_method == draco::MESH_SEQUENTIAL_ENCODING) {
    const bool varint = version >= DRACO_BITSTREAM_VERSION(2, 2);
    if (!count(varint, &faces) || !count(varint, &vertices)) return;
  } else if (h.encoder_method == draco::MESH_EDGEBREAKER_ENCODING) {
    std::uint8_t traversal = 0;
    std::uint32_t new_vertices = 0;
    if (!buf.Decode(&traversal)) return;
    if (version < DRACO_BITSTREAM_VERSION(2, 2) && !buf.Decode(&new_vertices)) return;
    const bool varint = version >= DRACO_BITSTREAM_VERSION(2, 0);
    if (!count(varint, &vertices) || !count(varint, &faces)) return;
  } else {
    return;
  }
  const std::string where = what + " (as its Draco header declares)";
  check_vertex_limit(where, vertices);
  check_face_limit(where, faces);
}

}  // namespace

int DracoSettings::position_bits() const {
  auto it = bits.find(position_id);
  return it == bits.end() ? 0 : it->second;
}

std::unique_ptr<draco::Mesh> decode_draco_mesh(std::string_view bytes, const std::string& what) {
  draco::DecoderBuffer buf;
  init_buffer(buf, bytes);
  auto type = draco::Decoder::GetEncodedGeometryType(&buf);
  if (!type.ok())
    throw InputError(what + " is not a Draco stream this build can decode (" +
                     type.status().error_msg_string() + ")");
  if (type.value() == draco::POINT_CLOUD)
    throw InputError(what +
                     " is a Draco point cloud: it has no faces, and a watermark lives in a "
                     "mesh's control cage; give a Draco mesh (encoded with faces)");
  if (type.value() != draco::TRIANGULAR_MESH)
    throw InputError(what + " holds an unknown Draco geometry type");
  check_declared_counts(bytes, what);
  init_buffer(buf, bytes);
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buf);
  if (!decoded.ok())
    throw InputError(what + ": Draco could not decode the mesh (" +
                     decoded.status().error_msg_string() + ")");
  std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
  const draco::PointAttribute* pos = mesh->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (!pos || pos->num_components() != 3)
    throw InputError(what + " has no 3-component POSITION attribute");
  // Two POSITION attributes make no sense to a reader (which is the surface?) and crash Draco's
  // own edgebreaker encoder when the mesh is written back (fuzz_gltf finding).
  if (const int n = mesh->NumNamedAttributes(draco::GeometryAttribute::POSITION); n != 1)
    throw InputError(what + " has " + std::to_string(n) +
                     " POSITION attributes; a Draco mesh must have exactly one");
  if (mesh->num_faces() == 0) throw InputError(what + " is a Draco mesh without faces");
  check_vertex_limit(what, mesh->num_points());
  check_face_limit(what, mesh->num_faces());
  // Draco does not check that a decoded face names existing points (a fuzzed stream read
  // past the point array: tests/corpus/fuzz/fuzz_drc/); every user indexes with them.
  for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f)
    for (int c = 0; c < 3; ++c)
      if (mesh->face(f)[c].value() >= mesh->num_points())
        throw InputError(what + ": Draco face " + std::to_string(f.value()) + " names point " +
                         std::to_string(mesh->face(f)[c].value()) + ", but the mesh has " +
                         std::to_string(mesh->num_points()) + " points");
  return mesh;
}

DracoSettings read_draco_settings(std::string_view bytes) {
  DracoSettings s;
  // Header: "DRACO", major, minor, encoder type, encoder method (0 sequential, 1 edgebreaker).
  s.edgebreaker = bytes.size() < 9 || static_cast<unsigned char>(bytes[8]) != 0;
  draco::DecoderBuffer buf;
  init_buffer(buf, bytes);
  draco::Decoder decoder;
  for (int t = 0; t < draco::GeometryAttribute::NAMED_ATTRIBUTES_COUNT; ++t)
    decoder.SetSkipAttributeTransform(static_cast<draco::GeometryAttribute::Type>(t));
  auto decoded = decoder.DecodeMeshFromBuffer(&buf);
  if (!decoded.ok()) return s;  // decode_draco_mesh already vouched for the stream
  const draco::Mesh& m = *decoded.value();
  bool have_position = false;
  for (int i = 0; i < m.num_attributes(); ++i) {
    const draco::PointAttribute* a = m.attribute(i);
    if (a->attribute_type() == draco::GeometryAttribute::POSITION && !have_position) {
      s.position_id = a->unique_id();
      have_position = true;
    }
    const draco::AttributeTransformData* td = a->GetAttributeTransformData();
    if (!td) continue;
    int b = 0;
    if (td->transform_type() == draco::ATTRIBUTE_QUANTIZATION_TRANSFORM) {
      draco::AttributeQuantizationTransform q;
      if (q.InitFromAttribute(*a)) b = q.quantization_bits();
    } else if (td->transform_type() == draco::ATTRIBUTE_OCTAHEDRON_TRANSFORM) {
      draco::AttributeOctahedronTransform o;
      if (o.InitFromAttribute(*a)) b = o.quantization_bits();
    }
    if (b > 0) s.bits[a->unique_id()] = b;
  }
  return s;
}

std::string encode_draco_mesh(const draco::Mesh& mesh, const DracoSettings& s, int position_bits,
                              const DracoGrid* grid) {
  if (position_bits < 0 || position_bits > 30)
    throw UsageError("Draco position quantisation must be 1..30 bits, got " +
                     std::to_string(position_bits));
  draco::ExpertEncoder enc(mesh);
  enc.SetEncodingMethod(s.edgebreaker ? draco::MESH_EDGEBREAKER_ENCODING
                                      : draco::MESH_SEQUENTIAL_ENCODING);
  enc.SetSpeedOptions(3, 3);  // draco_encoder's default compression level 7
  for (int i = 0; i < mesh.num_attributes(); ++i) {
    const draco::PointAttribute* a = mesh.attribute(i);
    int b = 0;
    if (auto it = s.bits.find(a->unique_id()); it != s.bits.end()) b = it->second;
    if (a->attribute_type() == draco::GeometryAttribute::POSITION && position_bits > 0)
      b = position_bits;
    // Only floating-point attributes are quantised; integer ones are stored losslessly.
    if (b <= 0 || (a->data_type() != draco::DT_FLOAT32 && a->data_type() != draco::DT_FLOAT64))
      continue;
    if (grid && grid->range > 0 && a->attribute_type() == draco::GeometryAttribute::POSITION &&
        a->num_components() == 3)
      enc.SetAttributeExplicitQuantization(i, b, 3, grid->origin, grid->range);
    else
      enc.SetAttributeQuantization(i, b);
  }
  draco::EncoderBuffer out;
  const draco::Status st = enc.EncodeToBuffer(&out);
  if (!st.ok())
    // Draco decoded this mesh but cannot encode it again (e.g. attributes of a fuzzed stream
    // its encoder rejects): a property of the input, refused with the way out, not a crash.
    throw InputError("Draco could not encode the mesh again (" + st.error_msg_string() +
                     "); write it without Draco compression (--no-draco)");
  return std::string(out.data(), out.size());
}

Positions draco_point_positions(const draco::Mesh& mesh) {
  const draco::PointAttribute* pos = mesh.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  Positions p(static_cast<Eigen::Index>(mesh.num_points()), 3);
  for (draco::PointIndex i(0); i < mesh.num_points(); ++i) {
    double v[3] = {0, 0, 0};
    pos->ConvertValue<double>(pos->mapped_index(i), 3, v);
    for (int c = 0; c < 3; ++c) p(static_cast<Eigen::Index>(i.value()), c) = v[c];
  }
  return p;
}

void set_draco_point_positions(draco::Mesh& mesh, const Positions& p) {
  const int id = mesh.GetNamedAttributeId(draco::GeometryAttribute::POSITION);
  draco::PointAttribute* pos = mesh.attribute(id);
  if (static_cast<std::size_t>(p.rows()) != mesh.num_points())
    throw InternalError("Draco write-back: " + std::to_string(p.rows()) + " positions for " +
                        std::to_string(mesh.num_points()) + " points");
  std::vector<Eigen::Index> row_of_value(pos->size(), -1);
  for (draco::PointIndex i(0); i < mesh.num_points(); ++i) {
    const Eigen::Index r = static_cast<Eigen::Index>(i.value());
    const draco::AttributeValueIndex avi = pos->mapped_index(i);
    Eigen::Index& seen = row_of_value[avi.value()];
    if (seen >= 0) {
      if (p.row(seen) != p.row(r))
        throw UsageError(
            "Draco write-back: two points sharing one position were given different "
            "positions (they are one cage vertex)");
      continue;
    }
    seen = r;
    const double v[3] = {p(r, 0), p(r, 1), p(r, 2)};
    if (pos->data_type() == draco::DT_FLOAT32) {
      const float f[3] = {static_cast<float>(v[0]), static_cast<float>(v[1]),
                          static_cast<float>(v[2])};
      pos->SetAttributeValue(avi, f);
    } else if (!pos->ConvertAndSetAttributeValue(avi, 3, v).ok()) {
      throw UsageError("Draco write-back: a position does not fit the attribute's data type");
    }
  }
}

std::unique_ptr<draco::Mesh> make_draco_mesh(const Positions& vertices,
                                             const std::vector<std::array<std::uint32_t, 3>>& tris,
                                             const std::vector<std::uint8_t>* added_edges) {
  auto m = std::make_unique<draco::Mesh>();
  const std::size_t nt = tris.size();
  m->set_num_points(static_cast<std::uint32_t>(3 * nt));
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false,
          sizeof(float) * 3, 0);
  const int pos_id = m->AddAttribute(ga, false, static_cast<std::uint32_t>(vertices.rows()));
  draco::PointAttribute* pos = m->attribute(pos_id);
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    const float f[3] = {static_cast<float>(vertices(v, 0)), static_cast<float>(vertices(v, 1)),
                        static_cast<float>(vertices(v, 2))};
    pos->SetAttributeValue(draco::AttributeValueIndex(static_cast<std::uint32_t>(v)), f);
  }
  draco::PointAttribute* edges = nullptr;
  if (added_edges) {
    draco::GeometryAttribute ea;
    ea.Init(draco::GeometryAttribute::GENERIC, nullptr, 1, draco::DT_UINT8, false, 1, 0);
    const int edge_id = m->AddAttribute(ea, false, 2);
    edges = m->attribute(edge_id);
    for (std::uint8_t k : {0, 1}) edges->SetAttributeValue(draco::AttributeValueIndex(k), &k);
    auto md = std::make_unique<draco::AttributeMetadata>();
    md->AddEntryString("name", "added_edges");
    m->AddAttributeMetadata(edge_id, std::move(md));
  }
  m->SetNumFaces(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    draco::Mesh::Face face;
    for (int c = 0; c < 3; ++c) {
      const draco::PointIndex pt(static_cast<std::uint32_t>(3 * t + c));
      face[c] = pt;
      pos->SetPointMapEntry(pt, draco::AttributeValueIndex(tris[t][c]));
      if (edges)
        edges->SetPointMapEntry(pt, draco::AttributeValueIndex((*added_edges)[3 * t + c] ? 1 : 0));
    }
    m->SetFace(draco::FaceIndex(static_cast<std::uint32_t>(t)), face);
  }
  // What Draco's own loaders do before encoding: equal values merged, then equal points.
  m->DeduplicateAttributeValues();
  m->DeduplicatePointIds();
  return m;
}

}  // namespace cagemark::detail
