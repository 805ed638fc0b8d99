// KHR_draco_mesh_compression on write. A marked Draco primitive is re-encoded from our own
// decode of its stream (the same points, in the same order, as tinygltf's decode that the cage
// was read from), so every point moves with its cage vertex and every other attribute, the
// attribute ids and the metadata go back into the new stream. The new stream may number its
// points differently (Draco reorders and may merge or split), so the accessors take their
// counts and bounds from a decode of the new stream, as the extension requires.
#include "core/error.h"
#include "formats/draco/draco_codec.h"
#include "formats/gltf/gltf_writer.h"
#include "formats/gltf/weld.h"

namespace cagemark::gltf {

namespace {

std::string prim_name(const PrimitivePart& p, const Document& d) {
  return "mesh " + std::to_string(p.mesh) + " primitive " + std::to_string(p.primitive) + " of '" +
         d.path + "'";
}

/// A glTF index as the JSON holds it: -1 unless a non-negative integer below `size`. The
/// guard lets non-integer ids through where tinygltf skips them (a fuzzed Draco extension named
/// attribute id 2e60: get<uint32_t>() of it was undefined behaviour).
std::int64_t json_index(const Json& v, std::size_t size) {
  std::int64_t i = -1;
  if (v.is_number_unsigned() && v.get<std::uint64_t>() < size)
    i = static_cast<std::int64_t>(v.get<std::uint64_t>());
  else if (v.is_number_integer() && v.get<std::int64_t>() >= 0 &&
           static_cast<std::uint64_t>(v.get<std::int64_t>()) < size)
    i = v.get<std::int64_t>();
  return i;
}

}  // namespace

detail::DracoGrid Writer::draco_grid(const std::vector<PrimitivePart>& all, int cage,
                                     const Positions* p) {
  Eigen::RowVector3d lo = Eigen::RowVector3d::Constant(1e300),
                     hi = Eigen::RowVector3d::Constant(-1e300);
  for (const PrimitivePart& q : all) {
    if (q.cage != cage || q.draco_view < 0 || q.position_accessor < 0) continue;
    const std::vector<double> pos = read_accessor(d_.model, q.position_accessor, model_bufs_, true);
    for (std::size_t k = 0; k < q.cage_vertex.size() && 3 * k + 2 < pos.size(); ++k) {
      Eigen::RowVector3d v(pos[3 * k], pos[3 * k + 1], pos[3 * k + 2]);
      if (p && q.cage_vertex[k] != detail::kNoVertex) v = p->row(q.cage_vertex[k]);
      // Draco quantises float32 values: the grid must hold them as floats.
      for (int c = 0; c < 3; ++c) v(c) = static_cast<float>(v(c));
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
  }
  detail::DracoGrid g;
  if (!(hi.x() >= lo.x())) return g;
  for (int c = 0; c < 3; ++c) g.origin[c] = static_cast<float>(lo(c));
  // The float origin may sit a rounding above the minimum: widen so every point is inside.
  const Eigen::RowVector3d o(g.origin[0], g.origin[1], g.origin[2]);
  g.range = static_cast<float>((hi - o).maxCoeff() * (1 + 1e-6));
  return g;
}

DracoNote Writer::reencode_draco(const PrimitivePart& part, const Positions* p, int position_bits,
                                 const std::vector<PrimitivePart>& all) {
  const std::string what = prim_name(part, d_);
  Json& pj = primitive_json(part);
  if (pj.contains("targets"))
    throw UsageError(what +
                     " has morph targets: Draco re-encoding reorders vertices and would break "
                     "them; write it uncompressed with --no-draco");
  const std::string stream = view_bytes(part.draco_view);
  std::unique_ptr<draco::Mesh> mesh = detail::decode_draco_mesh(stream, what);
  if (mesh->num_points() != part.cage_vertex.size())
    // Only a file that disagrees with itself gets here (accessors and Draco stream of different
    // sizes that tinygltf read anyway; fuzz_gltf finding): refused as input, not a crash.
    throw InputError(
        what + ": the Draco stream decodes to " + std::to_string(mesh->num_points()) +
        " points but its accessors describe " + std::to_string(part.cage_vertex.size()) +
        "; the file is inconsistent and cannot be written back with Draco (--no-draco)");
  if (p) {
    Positions pts = detail::draco_point_positions(*mesh);
    for (std::size_t k = 0; k < part.cage_vertex.size(); ++k)
      if (part.cage_vertex[k] != detail::kNoVertex)
        pts.row(static_cast<Eigen::Index>(k)) = p->row(part.cage_vertex[k]);
    detail::set_draco_point_positions(*mesh, pts);
  }
  const detail::DracoGrid grid = draco_grid(all, part.cage, p);
  const detail::DracoSettings settings = detail::read_draco_settings(stream);
  const std::string out = detail::encode_draco_mesh(*mesh, settings, position_bits, &grid);
  replaced_[part.draco_view] = out;
  DracoNote note;
  note.points_in = mesh->num_points();
  note.position_bits = position_bits > 0 ? position_bits : settings.position_bits();

  std::unique_ptr<draco::Mesh> back = detail::decode_draco_mesh(out, what + " (re-encoded)");
  const Json& ext = pj["extensions"]["KHR_draco_mesh_compression"];
  for (auto it = ext["attributes"].begin(); it != ext["attributes"].end(); ++it) {
    if (!pj["attributes"].contains(it.key())) continue;
    const std::int64_t ai = json_index(pj["attributes"][it.key()], json_["accessors"].size());
    const std::int64_t id = json_index(it.value(), std::size_t(INT32_MAX) + 1);
    if (ai < 0 || id < 0) continue;  // tinygltf did not decode it either
    const std::size_t a = static_cast<std::size_t>(ai);
    const draco::PointAttribute* att = back->GetAttributeByUniqueId(static_cast<std::uint32_t>(id));
    if (!att)
      throw InternalError(what + ": attribute " + it.key() +
                          " is missing from the re-encoded stream");
    if (const auto b = settings.bits.find(static_cast<std::uint32_t>(id));
        b != settings.bits.end() && it.key() != "POSITION")
      note.requantised[it.key()] = b->second;
    Json& aj = json_["accessors"][a];
    aj["count"] = back->num_points();
    const bool float_data = att->data_type() == draco::DT_FLOAT32;
    if (!(it.key() == "POSITION" || (float_data && aj.contains("min")))) continue;
    const int nc = att->num_components();
    std::vector<double> raw(static_cast<std::size_t>(nc) * back->num_points());
    for (draco::PointIndex i(0); i < back->num_points(); ++i)
      att->ConvertValue<double>(att->mapped_index(i), static_cast<std::int8_t>(nc),
                                &raw[static_cast<std::size_t>(nc) * i.value()]);
    set_min_max(static_cast<int>(a), raw);
  }
  if (pj.contains("indices") && json_index(pj["indices"], json_["accessors"].size()) >= 0) {
    Json& ij =
        json_["accessors"]
             [static_cast<std::size_t>(json_index(pj["indices"], json_["accessors"].size()))];
    ij["count"] = 3 * back->num_faces();
    const int ct = ij.value("componentType", 0);
    if ((ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT && back->num_points() > 65536) ||
        (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && back->num_points() > 256))
      ij["componentType"] = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    ij.erase("min");
    ij.erase("max");
  }
  note.points_out = back->num_points();
  return note;
}

void Writer::decompress_draco(const PrimitivePart& part, const Positions* p) {
  Json& pj = primitive_json(part);
  const Json ext = pj["extensions"]["KHR_draco_mesh_compression"];
  const int buffer =
      json_["bufferViews"][static_cast<std::size_t>(part.draco_view)].value("buffer", 0);
  // The stream's view is reused for the indices; every attribute gets a view of its own.
  if (pj.contains("indices") && json_index(pj["indices"], d_.model.accessors.size()) >= 0) {
    const int ia = static_cast<int>(json_index(pj["indices"], d_.model.accessors.size()));
    const auto& acc = d_.model.accessors[static_cast<std::size_t>(ia)];
    const std::vector<double> raw = read_accessor(d_.model, ia, model_bufs_, false);
    int ct = acc.componentType;
    if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT && raw.size() > 0 &&
        *std::max_element(raw.begin(), raw.end()) >=
            (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ? 65535 : 255))
      ct = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    replaced_[part.draco_view] = pack(raw, ct);
    Json& vj = json_["bufferViews"][static_cast<std::size_t>(part.draco_view)];
    vj.erase("byteStride");
    vj["target"] = kElementArrayBuffer;
    Json& aj = json_["accessors"][static_cast<std::size_t>(ia)];
    aj["bufferView"] = part.draco_view;
    aj["componentType"] = ct;
    aj["count"] = raw.size();
    aj.erase("byteOffset");
    // The decoded indices, not the pre-Draco bounds the input may declare (Draco renumbers).
    if (aj.contains("min") || aj.contains("max")) set_min_max(ia, raw);
  } else {
    replaced_[part.draco_view] = std::string();
  }
  for (auto it = ext["attributes"].begin(); it != ext["attributes"].end(); ++it) {
    if (!pj["attributes"].contains(it.key()) ||
        json_index(it.value(), std::size_t(INT32_MAX) + 1) < 0)
      continue;
    const std::int64_t ai = json_index(pj["attributes"][it.key()], d_.model.accessors.size());
    if (ai < 0) continue;  // tinygltf did not decode it either
    const int a = static_cast<int>(ai);
    const auto& acc = d_.model.accessors[static_cast<std::size_t>(a)];
    std::vector<double> raw = read_accessor(d_.model, a, model_bufs_, false);
    const bool position = a == part.position_accessor;
    if (position && p)
      for (std::size_t k = 0; k < part.cage_vertex.size(); ++k)
        if (part.cage_vertex[k] != detail::kNoVertex)
          for (int c = 0; c < 3; ++c)
            raw[3 * k + static_cast<std::size_t>(c)] =
                quantize_component((*p)(part.cage_vertex[k], c), acc.componentType, acc.normalized);
    Json& aj = json_["accessors"][static_cast<std::size_t>(a)];
    aj["bufferView"] = new_view(buffer, pack(raw, acc.componentType), kArrayBuffer);
    aj["count"] = acc.count;
    aj.erase("byteOffset");
    // Bounds must match the data written: the decoded values, not the pre-Draco ones the
    // input may have declared.
    if (position || aj.contains("min") || aj.contains("max")) set_min_max(a, raw);
  }
  pj["extensions"].erase("KHR_draco_mesh_compression");
  if (pj["extensions"].empty()) pj.erase("extensions");
}

std::vector<WrittenFile> GltfAsset::write(const std::string& output,
                                          const std::vector<Positions>& positions,
                                          const AssetWriteOptions& options) const {
  if (positions.size() > meshes.size())
    throw UsageError("glTF write-back: positions for " + std::to_string(positions.size()) +
                     " cages, the asset has " + std::to_string(meshes.size()));
  const bool any_draco = std::any_of(prims_.begin(), prims_.end(),
                                     [](const PrimitivePart& p) { return p.draco_view >= 0; });
  if (options.draco_bits > 0 && !any_draco)
    throw UsageError("--draco-bits applies to Draco-compressed input; '" + doc_.path +
                     "' has no KHR_draco_mesh_compression primitive");
  if (options.draco_bits < 0 || options.draco_bits > 30)
    throw UsageError("--draco-bits must be 1..30, got " + std::to_string(options.draco_bits));
  std::vector<Positions> written(positions.size());
  for (std::size_t c = 0; c < positions.size(); ++c) {
    if (positions[c].rows() == 0) continue;
    if (static_cast<std::size_t>(positions[c].rows()) != meshes[c].cage.num_vertices())
      throw UsageError("glTF write-back: " + std::to_string(positions[c].rows()) +
                       " positions for " + meshes[c].label + ", which has " +
                       std::to_string(meshes[c].cage.num_vertices()) + " vertices");
    written[c] = positions[c];
    detail::unify_coincident(written[c], coincident_[c]);
  }
  Writer w(doc_);
  std::map<int, DracoNote> notes;  // per cage, over its Draco primitives
  for (const PrimitivePart& part : prims_) {
    const Positions* p = nullptr;
    if (part.cage >= 0 && static_cast<std::size_t>(part.cage) < written.size() &&
        written[static_cast<std::size_t>(part.cage)].rows() > 0)
      p = &written[static_cast<std::size_t>(part.cage)];
    if (part.position_accessor < 0) continue;
    if (part.draco_view >= 0) {
      if (options.no_draco) {
        w.decompress_draco(part, p);
      } else if (p) {
        const DracoNote n = w.reencode_draco(
            part, p, options.draco_bits_for(static_cast<std::size_t>(part.cage)), prims_);
        DracoNote& sum = notes[part.cage];
        sum.points_in += n.points_in;
        sum.points_out += n.points_out;
        sum.position_bits = std::max(sum.position_bits, n.position_bits);
        sum.requantised.update(n.requantised);
      }
    } else if (p) {
      w.move_vertices(part, *p);
    }
  }
  if (options.notes)
    for (const auto& [cage, n] : notes)
      (*options.notes)[std::to_string(cage)]["draco"] = {{"position_bits", n.position_bits},
                                                         {"points_in", n.points_in},
                                                         {"points_out", n.points_out},
                                                         {"requantised", n.requantised}};
  if (options.no_draco && any_draco) w.drop_draco_extension();
  return w.finish(output);
}

}  // namespace cagemark::gltf
