// Crate layer → Mesh prims: the prim specs, their composition arcs, and the UsdGeomMesh
// attributes read into the USDA reader's RawMesh, so both formats map USD to cages by the same
// code (usda_mesh.h). See crate.h for which meshes are marked and how points are written.
#include <algorithm>
#include <map>
#include <sstream>
#include <unordered_map>

#include "core/error.h"
#include "core/limits.h"
#include "formats/text/text_scan.h"
#include "formats/usd/crate.h"
#include "formats/usd/crate_file.h"
#include "formats/usd/usda_mesh.h"

namespace cagemark {

namespace {

using namespace usd::crate;
using Fields = std::vector<std::pair<std::string, ValueRep>>;

const ValueRep* find_field(const Fields& fs, const char* name) {
  for (const auto& [n, r] : fs)
    if (n == name) return &r;
  return nullptr;
}

/// What a layer says about one prim spec.
struct PrimInfo {
  usd::Specifier specifier = usd::Specifier::Over;
  std::string type;
  std::vector<std::string> arcs;  ///< reasons its geometry may come from elsewhere
};

struct Layer {
  const CrateFile& f;
  DecodeBudget* budget;
  std::unordered_map<std::string, std::size_t> spec_at;  ///< path → spec index
  std::map<std::string, PrimInfo> prims;
  /// Every array payload of the layer → the "<path>:<field>" values that use it.
  std::unordered_map<std::uint64_t, std::vector<std::string>> array_users;
  /// Time samples read once each (they may be shared too): payload → the samples' arrays.
  std::unordered_map<std::uint64_t, std::vector<std::uint64_t>> sample_arrays;

  void spend(std::size_t n) const { budget->take(n, f.label); }

  const Fields* fields(const std::string& path, Fields& storage) const {
    const auto it = spec_at.find(path);
    if (it == spec_at.end()) return nullptr;
    storage = f.spec_fields(f.specs[it->second]);
    return &storage;
  }
};

std::string arc_text(const std::vector<AssetArc>& arcs) {
  std::string s;
  for (std::size_t i = 0; i < arcs.size() && i < 3; ++i)
    s += (i ? ", @" : "@") + arcs[i].asset + "@" +
         (arcs[i].prim.empty() ? "" : "<" + arcs[i].prim + ">");
  if (arcs.size() > 3) s += ", ...";
  return s;
}

void read_prim(Layer& L, CrateDocument& doc, const std::string& path, const Fields& fs) {
  PrimInfo p;
  if (const ValueRep* r = find_field(fs, "specifier")) {
    const std::uint32_t s = read_inlined_u32(L.f, *r, Type::Specifier, "specifier");
    if (s > 2) L.f.fail("prim " + path + " has the unknown specifier " + std::to_string(s));
    p.specifier = static_cast<usd::Specifier>(s == 0 ? 0 : s == 1 ? 1 : 2);
  }
  if (const ValueRep* r = find_field(fs, "typeName")) p.type = read_token(L.f, *r, "typeName");
  static const char* asset_arcs[][2] = {{"references", "a reference"}, {"payload", "a payload"}};
  for (const auto& a : asset_arcs) {
    const ValueRep* r = find_field(fs, a[0]);
    if (!r) continue;
    const std::vector<AssetArc> arcs = read_asset_arcs(L.f, *r, a[0]);
    if (arcs.empty()) continue;
    for (const AssetArc& x : arcs)
      if (!x.asset.empty()) doc.arc_assets.push_back(x.asset);
    doc.arcs.push_back(path + ": " + a[0] + " " + arc_text(arcs));
    p.arcs.push_back("mesh geometry comes from " + std::string(a[1]) + " (" + arc_text(arcs) +
                     ") on " + path);
  }
  static const char* path_arcs[][2] = {{"inherits", "an inherits arc"},
                                       {"specializes", "a specializes arc"},
                                       {"variantSetNames", "a variant set"}};
  for (const auto& a : path_arcs)
    if (find_field(fs, a[0])) {
      doc.arcs.push_back(path + ": " + a[0]);
      p.arcs.push_back("mesh geometry comes from " + std::string(a[1]) + " on " + path);
    }
  L.prims[path] = std::move(p);
}

void index_arrays(Layer& L, const std::string& path, const Fields& fs) {
  for (const auto& [name, r] : fs) {
    if (r.is_array() && !r.is_inlined() && r.payload() != 0)
      L.array_users[r.payload()].push_back(path + ":" + name);
    if (r.type() == Type::TimeSamples && !r.is_inlined() && !r.is_array()) {
      auto it = L.sample_arrays.find(r.payload());
      if (it == L.sample_arrays.end()) {
        const TimeSamples ts = read_time_samples(L.f, r, "timeSamples");
        std::vector<std::uint64_t> arrays;
        for (const ValueRep& v : ts.values)
          if (v.is_array() && !v.is_inlined() && v.payload() != 0) arrays.push_back(v.payload());
        it = L.sample_arrays.emplace(r.payload(), std::move(arrays)).first;
      }
      L.spend(it->second.size() + 1);
      for (std::uint64_t a : it->second) L.array_users[a].push_back(path + ":" + name);
    }
  }
}

Layer read_layer(const CrateFile& f, CrateDocument& doc, DecodeBudget* budget) {
  Layer L{f, budget, {}, {}, {}, {}};
  for (std::size_t k = 0; k < f.specs.size(); ++k) {
    const std::string& path = f.path(f.specs[k].path, "spec");
    if (!L.spec_at.emplace(path, k).second) f.fail("two specs for " + path);
  }
  Fields fs;
  for (const Spec& s : f.specs) {
    const std::string& path = f.paths[s.path];
    fs = f.spec_fields(s);
    if (s.type == SpecType::PseudoRoot) {
      if (const ValueRep* r = find_field(fs, "subLayers"))
        doc.sublayers = read_string_vector(f, *r, "subLayers");
    } else if (s.type == SpecType::Prim) {
      read_prim(L, doc, path, fs);
    }
    index_arrays(L, path, fs);
  }
  check_mesh_limit(f.label, static_cast<std::size_t>(std::count_if(
                                L.prims.begin(), L.prims.end(),
                                [](const auto& p) { return p.second.type == "Mesh"; })));
  return L;
}

// ---- one mesh ------------------------------------------------------------------------------

/// The composition reasons of a mesh: its own and its ancestors' arcs, over/class, variants.
std::vector<std::string> hidden_reasons(const Layer& L, const std::string& path) {
  std::vector<std::string> r;
  for (std::string p = path; !p.empty() && p != "/";) {
    const auto it = L.prims.find(p);
    if (it != L.prims.end()) {
      r.insert(r.end(), it->second.arcs.begin(), it->second.arcs.end());
      if (it->second.specifier == usd::Specifier::Over)
        r.push_back("mesh is in 'over' " + p +
                    ", an override of a prim that another layer defines");
      if (it->second.specifier == usd::Specifier::Class)
        r.push_back("mesh is in the class prim " + p +
                    ", which is abstract (drawn only through prims "
                    "that inherit or reference it)");
    }
    const std::size_t cut = p.find_last_of("/{");
    if (cut != std::string::npos && p[cut] == '{')
      r.push_back("mesh is inside variant " + p.substr(cut, p.find('}', cut) - cut + 1) + " of " +
                  p.substr(0, cut));
    p = cut == std::string::npos || cut == 0 ? std::string() : p.substr(0, cut);
  }
  if (r.size() > 3) r.resize(3);
  return r;
}

struct Attr {
  const ValueRep* def = nullptr;
  const ValueRep* samples = nullptr;
  Fields storage;
};

Attr attribute(const Layer& L, const std::string& prim, const char* name) {
  Attr a;
  if (!L.fields(prim + "." + name, a.storage)) return a;
  a.def = find_field(a.storage, "default");
  a.samples = find_field(a.storage, "timeSamples");
  if (a.def && a.def->type() == Type::ValueBlock) a.def = nullptr;  // `= None`
  return a;
}

template <class Raw>
void mark_presence(Raw& raw, const Attr& a) {
  raw.present = a.def != nullptr;
  raw.time_samples = a.samples != nullptr;
}

void read_ints(const Layer& L, const std::string& prim, const char* name, std::size_t max,
               usd::RawInts& out) {
  const Attr a = attribute(L, prim, name);
  mark_presence(out, a);
  if (a.def) out.values = read_int_array(L.f, *a.def, max, name);
  L.spend(out.values.size());
}

void read_floats(const Layer& L, const std::string& prim, const char* name, usd::RawFloats& out) {
  const Attr a = attribute(L, prim, name);
  mark_presence(out, a);
  if (a.def)
    for (double v : read_float_array(L.f, *a.def, limits().max_face_indices, name))
      out.values.push_back(static_cast<double>(static_cast<float>(v)));
  L.spend(out.values.size());
}

void read_token_attr(const Layer& L, const std::string& prim, const char* name,
                     usd::RawToken& out) {
  const Attr a = attribute(L, prim, name);
  mark_presence(out, a);
  if (a.def) out.value = read_token(L.f, *a.def, name);
}

CratePointArray point_array(const Layer& L, ValueRep r, const char* what) {
  const NumericArray a = read_vec3_array(L.f, r, limits().max_vertices, what);
  if (a.type == Type::Vec3h)
    L.f.fail(std::string(what) +
             " is stored as half floats (point3h[]), which cagemark does not mark");
  L.spend(a.values.size());
  CratePointArray p;
  p.offset = a.data_offset;
  p.type = a.type == Type::Vec3d ? ScalarType::Float64 : ScalarType::Float32;
  p.values = a.values;
  return p;
}

/// The points arrays of a mesh: the default first (or the earliest sample), then every sample.
/// Returns why the mesh cannot be marked ("" when it can).
std::string read_points(const Layer& L, const std::string& prim, CrateMesh& m,
                        usd::RawPoints& raw) {
  const Attr a = attribute(L, prim, "points");
  raw.present = a.def || a.samples;
  if (a.def) {
    m.points.push_back(point_array(L, *a.def, "points"));
    m.points.back().is_default = true;
  }
  if (a.samples) {
    m.animated = true;
    const TimeSamples ts = read_time_samples(L.f, *a.samples, "points.timeSamples");
    L.spend(ts.times.size());
    std::vector<std::pair<double, ValueRep>> order;
    for (std::size_t k = 0; k < ts.times.size(); ++k) order.emplace_back(ts.times[k], ts.values[k]);
    std::stable_sort(order.begin(), order.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    for (const auto& [t, v] : order) {
      if (v.type() == Type::ValueBlock) continue;
      if (!v.is_array() || (v.type() != Type::Vec3f && v.type() != Type::Vec3d))
        return "a points time sample (time " + std::to_string(t) + ") is stored as " + type_name(v);
      CratePointArray p = point_array(L, v, "points time sample");
      p.time = t;
      m.points.push_back(std::move(p));
    }
  }
  if (m.points.empty()) return "";
  raw.type = m.points[0].type;
  raw.values = m.points[0].values;
  raw.present = true;
  for (const CratePointArray& p : m.points)
    if (p.values.size() != raw.values.size() || p.type != raw.type)
      return "points time samples change the point count or type (time " + std::to_string(p.time) +
             "), so no single cage describes the animation";
  // Equal arrays are stored once: one that another value uses would move that value too.
  std::vector<std::uint64_t> mine;
  for (const CratePointArray& p : m.points) mine.push_back(p.offset - 8);
  for (std::uint64_t o : mine) {
    const auto it = L.array_users.find(o);
    if (it == L.array_users.end()) continue;
    for (const std::string& user : it->second)
      if (user != prim + ".points:default" && user != prim + ".points:timeSamples")
        return "its points array is stored once for it and " + user +
               " (the crate shares equal arrays), so marking it would change both";
  }
  return "";
}

std::string format_values(const std::vector<double>& v) {
  std::ostringstream s;
  s.precision(9);
  if (v.size() == 1) {
    s << v[0];
    return s.str();
  }
  s << "(";
  for (std::size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  s << ")";
  return s.str();
}

std::vector<std::string> read_xform_ops(const Layer& L, const std::string& prim) {
  std::vector<std::string> out;
  const Attr order = attribute(L, prim, "xformOpOrder");
  if (!order.def) return out;
  for (const std::string& op : read_token_vector(L.f, *order.def, "xformOpOrder")) {
    const std::string name = op.rfind("!invert!", 0) == 0 ? op.substr(8) : op;
    const Attr a = attribute(L, prim, name.c_str());
    std::string s = op;
    if (a.def) {
      const std::vector<double> v = read_numeric_scalar(L.f, *a.def, "xformOp");
      s += " = " + (v.empty() ? type_name(*a.def) : format_values(v));
    }
    if (a.samples)
      s += " (" + std::to_string(read_time_samples(L.f, *a.samples, "xformOp").times.size()) +
           " time samples)";
    out.push_back(std::move(s));
  }
  return out;
}

/// "catmullClark, edgeAndCorner, 12 crease edges, 2 corners, 1 hole" from the authored values
/// (fallbacks where unauthored), for listings of meshes that may be no cage.
std::string tag_summary(const usd::RawMesh& r) {
  const auto token = [](const usd::RawToken& t, const char* fallback) {
    return t.present ? t.value : std::string(fallback);
  };
  std::string s = token(r.subdivision_scheme, "catmullClark") + ", " +
                  token(r.interpolate_boundary, "edgeAndCorner");
  if (r.triangle_subdivision_rule.present) s += ", triangles " + r.triangle_subdivision_rule.value;
  if (r.orientation.present && r.orientation.value != "rightHanded")
    s += ", " + r.orientation.value;
  std::size_t crease_edges = 0;
  for (std::int64_t n : r.crease_lengths.values)
    crease_edges += n > 1 ? static_cast<std::size_t>(n - 1) : 0;
  if (crease_edges) s += ", " + std::to_string(crease_edges) + " crease edges";
  if (!r.corner_indices.values.empty())
    s += ", " + std::to_string(r.corner_indices.values.size()) + " corners";
  if (!r.hole_indices.values.empty())
    s += ", " + std::to_string(r.hole_indices.values.size()) + " holes";
  return s;
}

CrateMesh read_mesh(const Layer& L, const std::string& path, const PrimInfo& info) {
  CrateMesh m;
  m.path = path;
  m.specifier = usd::specifier_name(info.specifier);
  usd::RawMesh raw;
  raw.path = path;
  raw.specifier = info.specifier;
  raw.hidden = hidden_reasons(L, path);
  m.composed = !raw.hidden.empty();
  for (const std::string& r : raw.hidden) m.unmarkable += (m.unmarkable.empty() ? "" : "; ") + r;
  const std::string points_problem = read_points(L, path, m, raw.points);
  read_ints(L, path, "faceVertexCounts", limits().max_faces, raw.face_vertex_counts);
  read_ints(L, path, "faceVertexIndices", limits().max_face_indices, raw.face_vertex_indices);
  read_ints(L, path, "creaseIndices", limits().max_face_indices, raw.crease_indices);
  read_ints(L, path, "creaseLengths", limits().max_face_indices, raw.crease_lengths);
  read_ints(L, path, "cornerIndices", limits().max_face_indices, raw.corner_indices);
  read_ints(L, path, "holeIndices", limits().max_faces, raw.hole_indices);
  read_floats(L, path, "creaseSharpnesses", raw.crease_sharpnesses);
  read_floats(L, path, "cornerSharpnesses", raw.corner_sharpnesses);
  read_token_attr(L, path, "subdivisionScheme", raw.subdivision_scheme);
  read_token_attr(L, path, "interpolateBoundary", raw.interpolate_boundary);
  read_token_attr(L, path, "triangleSubdivisionRule", raw.triangle_subdivision_rule);
  read_token_attr(L, path, "orientation", raw.orientation);
  m.xform_ops = read_xform_ops(L, path);
  std::string missing = usd::missing_geometry(raw);
  for (std::size_t at; (at = missing.find(" (line 0)")) != std::string::npos;) missing.erase(at, 9);
  m.tags = tag_summary(raw);
  m.points_count = raw.points.values.size() / 3;
  m.faces_count = raw.face_vertex_counts.values.size();
  std::string invalid;
  if (missing.empty()) {
    // A mesh that is no cage even through its manifold split (degenerate faces, points on no
    // face) is reported and left alone, the others marked.
    try {
      m.cage = usd::build_cage(raw, L.f.label, m.left_handed);
      m.has_cage = true;
    } catch (const InputError& e) {
      const std::string what = e.what();
      const std::string lead = ": Mesh " + path + ": ";
      const std::size_t at = what.find(lead);
      invalid =
          "not a valid cage: " + (at == std::string::npos ? what : what.substr(at + lead.size()));
    }
  }
  if (m.unmarkable.empty())
    m.unmarkable = !missing.empty() ? missing : !points_problem.empty() ? points_problem : invalid;
  return m;
}

}  // namespace

void DecodeBudget::take(std::size_t n, const std::string& where) {
  values += n;
  check_buffer_limit(
      where + ": array values decoded (an array shared by several values counts for each)",
      values * sizeof(double));
}

CrateDocument parse_crate(const std::string& bytes, const std::string& name, DecodeBudget* budget) {
  DecodeBudget own;
  if (!budget) budget = &own;
  const CrateFile f = read_crate_structure(bytes, name);
  CrateDocument doc;
  doc.source = bytes;
  doc.name = name;
  doc.version = f.version_string();
  const Layer L = read_layer(f, doc, budget);
  for (const auto& [path, info] : L.prims)
    if (info.type == "Mesh") doc.meshes.push_back(read_mesh(L, path, info));
  return doc;
}

}  // namespace cagemark
