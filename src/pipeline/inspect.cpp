#include "pipeline/inspect.h"

#include <algorithm>
#include <memory>

#include "core/error.h"
#include "formats/asset.h"
#include "spectral/basis.h"
#include "symmetry/group.h"
#include "watermark/mark.h"
#include "watermark/plan.h"

namespace cagemark {

nlohmann::json manifold_split_json(const ManifoldSplit& s) {
  return {{"non_manifold_edges", s.non_manifold_edges},
          {"split_vertices", s.split_vertices},
          {"bow_tie_vertices", s.bow_tie_vertices},
          {"added_vertices", s.added_vertices()}};
}

namespace {

constexpr std::size_t kSpectrumShown = 16;

/// The lowest non-null eigenvalues and their amplitudes (Eq. 6) of the normalised cage.
void add_spectrum(const Cage& c, CageInspection& r) {
  const std::size_t show = std::min(r.coefficients, kSpectrumShown);
  const SpectralBasis b = compute_basis(c.topology, show);
  const Eigen::MatrixXd coef =
      coefficients(b, normalise(c.positions, normalisation_of(c.positions)));
  for (std::size_t i = b.null_dimension; i < b.null_dimension + show && i < b.size(); ++i) {
    r.eigenvalues.push_back(b.eigenvalues(static_cast<Eigen::Index>(i)));
    r.amplitudes.push_back(coef.row(static_cast<Eigen::Index>(i)).norm());
  }
}

/// The group (tolerance of a default-strength mark) and what --layout auto would do.
void add_symmetry(const Cage& c, CageInspection& r) {
  const WatermarkOptions defaults;
  SymmetryOptions so;
  so.tolerance = defaults.symmetry_tolerance * defaults.alpha;
  const SymmetryGroup group = find_symmetry_group(c.topology, c.positions, so);
  r.symmetry = group_json(group);
  r.symmetry_text = summarise(group).text;
  try {
    WatermarkOptions wo;
    wo.layout = LayoutChoice::Auto;
    const Prepared p = prepare_cage(c, wo);
    r.symmetry["layout"] = layout_name(p.plan.layout);
    r.symmetry["carriers"] = p.plan.carriers;
    r.symmetry["note"] = p.plan.layout_note;
    r.symmetry_text += "; a 32-bit mark with --layout auto: " + p.plan.layout_note;
  } catch (const CapacityError& e) {
    r.symmetry["note"] = e.what();
  }
}

/// Capacity of the cage the mark lives on (the split of a non-manifold cage).
void add_capacity(CageInspection& r, const Cage& c) {
  const std::size_t n = c.num_vertices(), null_dim = connected_components(c.topology);
  r.coefficients = n > null_dim ? n - null_dim : 0;
  r.max_bits_rate_1_2 = max_payload_bits(r.coefficients, 2);
  r.max_bits_rate_1_3 = max_payload_bits(r.coefficients, 3);
  r.vertices_needed_32_bits_rate_1_2 = coefficients_needed(32, 2, 3) + r.components;
  r.vertices_needed_32_bits_rate_1_3 = coefficients_needed(32, 3, 3) + r.components;
}

/// What the manifold split of a non-manifold cage does (null for a 2-manifold).
nlohmann::json split_inspection(const Cage& c, const MarkingCage& mk) {
  if (!mk.split) return nullptr;
  const ManifoldSplit& s = *mk.split;
  nlohmann::json j = manifold_split_json(s);
  j["problem"] = manifold_problem(c.topology);
  j["text"] = std::to_string(s.non_manifold_edges) +
              " edges on 3+ faces or twice in one "
              "direction, " +
              std::to_string(s.split_vertices) + " vertices split (" +
              std::to_string(s.bow_tie_vertices) + " bow-ties), " +
              std::to_string(s.added_vertices()) +
              " copies added; embed marks the split, capacity and spectrum below are its";
  return j;
}

CageInspection inspect_cage(const AssetMesh& m) {
  Cage input = m.cage;
  resolve_default_scheme(input);  // embed's: an all-triangle cage without a scheme is Loop
  const MarkingCage mk = marking_cage(input);
  const Cage& c = mk.cage;
  CageInspection r;
  r.non_manifold = split_inspection(input, mk);
  r.name = c.name;
  r.label = m.label;
  r.where = m.where;
  r.topology = describe(input.topology);
  r.vertices = input.num_vertices();
  r.faces = input.topology.num_faces();
  r.edges = unique_edges(input.topology).size();
  r.components = connected_components(input.topology);
  for (auto s : input.topology.face_sizes) (s == 3 ? r.triangles : s == 4 ? r.quads : r.ngons)++;
  r.scheme = c.tags.scheme;
  r.scheme_given = c.tags.scheme_given;
  r.boundary = c.tags.boundary;
  r.creases = input.tags.creases.size();
  r.corners = input.tags.corners.size();
  r.holes = c.tags.holes.size();
  r.bbox = bounding_box(c.positions);
  add_capacity(r, c);
  add_spectrum(c, r);
  add_symmetry(c, r);
  return r;
}

}  // namespace

nlohmann::json CageInspection::to_json() const {
  nlohmann::json j;
  j["name"] = name;
  j["label"] = label;
  j["where"] = where;
  j["vertices"] = vertices;
  j["faces"] = faces;
  j["face_types"] = {{"triangles", triangles}, {"quads", quads}, {"ngons", ngons}};
  j["edges"] = edges;
  j["components"] = components;
  j["scheme"] = scheme_name(scheme);
  j["scheme_given"] = scheme_given;
  j["boundary_interpolation"] = boundary_name(boundary);
  j["creases"] = creases;
  j["corners"] = corners;
  j["holes"] = holes;
  j["bbox"] = {{"min", {bbox.min.x(), bbox.min.y(), bbox.min.z()}},
               {"max", {bbox.max.x(), bbox.max.y(), bbox.max.z()}}};
  j["spectrum"] = {{"eigenvalues", eigenvalues}, {"amplitudes", amplitudes}};
  j["capacity"] = {{"coefficients", coefficients},
                   {"max_bits_rate_1_2", max_bits_rate_1_2},
                   {"max_bits_rate_1_3", max_bits_rate_1_3},
                   {"vertices_needed_32_bits_rate_1_2", vertices_needed_32_bits_rate_1_2},
                   {"vertices_needed_32_bits_rate_1_3", vertices_needed_32_bits_rate_1_3}};
  j["symmetry"] = symmetry;
  if (!non_manifold.is_null()) j["non_manifold"] = non_manifold;
  return j;
}

nlohmann::json AssetInspection::to_json() const {
  nlohmann::json j{{"path", path}, {"format", format}, {"cages", nlohmann::json::array()}};
  for (const CageInspection& c : cages) j["cages"].push_back(c.to_json());
  j["notes"] = notes;
  return j;
}

AssetInspection inspect_file(const std::string& path) {
  const std::unique_ptr<Asset> asset = read_asset(path);
  AssetInspection r;
  r.path = path;
  r.format = asset_format_name(asset->format);
  for (const AssetMesh& m : asset->meshes) r.cages.push_back(inspect_cage(m));
  r.notes = asset->notes;
  return r;
}

}  // namespace cagemark
