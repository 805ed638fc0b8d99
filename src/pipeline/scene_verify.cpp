#include "pipeline/scene_verify.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "mesh/mesh.h"
#include "registry/signature.h"

namespace cagemark {

SuspectScene::SuspectScene(std::vector<Mesh> meshes) : meshes_(std::move(meshes)) {
  for (Mesh& m : meshes_) {
    try {
      m.signature = surface_signature(m.cage->topology, m.cage->positions);
      m.has_signature = true;
    } catch (const InputError&) {
      m.has_signature = false;  // no area: matched by its counts only
    }
    m.vertex_signature = vertex_signature(m.cage->topology, m.cage->positions);
  }
}

const SceneParts& SuspectScene::parts() const {
  std::call_once(once_, [this] {
    std::vector<SceneMeshView> views;
    for (const Mesh& m : meshes_)
      views.push_back({&m.cage->topology, &m.cage->positions, m.placements});
    parts_ = std::make_unique<SceneParts>(views);
  });
  return *parts_;
}

Deadline::Deadline(double seconds)
    : seconds_(seconds),
      end_(std::chrono::steady_clock::now() +
           std::chrono::duration_cast<std::chrono::steady_clock::duration>(
               std::chrono::duration<double>(seconds > 0 ? seconds : 0))) {}

bool Deadline::passed() const { return seconds_ > 0 && std::chrono::steady_clock::now() >= end_; }

namespace {

bool is_vertex_correspondence(const std::string& method) {
  return method == "identity" || method == "registration" || method == "nearest";
}

/// The affine-invariant vertex moments of two vertex sets agree (SignatureTolerance's bounds).
bool vertex_moments_agree(const VertexSignature& a, const VertexSignature& b) {
  const SignatureTolerance tol;
  if (!a.valid || !b.valid) return false;
  return std::abs(a.kurtosis - b.kurtosis) <= tol.kurtosis_relative * b.kurtosis &&
         std::abs(a.skewness - b.skewness) <= tol.skewness_absolute + 0.03 * b.skewness;
}

/// A candidate of the synchronisation stage: a whole mesh or an assembly, by signature distance.
struct SyncCandidate {
  double distance = 0;
  std::size_t mesh = 0;
  const Assembly* assembly = nullptr;
};

/// The running search of one recorded cage: the best verdict so far and the union bound.
class Search {
 public:
  Search(const CageRecord& rec, const AnalysisSource& analysis, const Bytes& key, double threshold)
      : rec_(rec), analysis_(analysis), key_(key), threshold_(threshold) {}

  /// Verifies one candidate; true when the search is over (detected, or the cage's copy found).
  bool consider(const Topology& t, const Positions& p, Align align, bool sync, std::size_t mesh,
                const Assembly* assembly, const SceneBudget& budget, bool sync_coarse = true) {
    CageVerdict v =
        verify_cage(rec_, analysis_(), t, p, key_, align, threshold_, sync, sync_coarse);
    v.suspect_mesh = mesh;
    if (assembly) v.scene = assembly_json(*assembly);
    if (v.correspondence != "none") {
      ++extracted_;
      v.extraction.false_alarm_probability =
          std::min(1.0, v.extraction.false_alarm_probability * static_cast<double>(extracted_));
      v.detected = v.extraction.false_alarm_probability < threshold_;
    }
    const bool first = !have_;
    if (first || better(v, best_)) {
      best_ = std::move(v);
      have_ = true;
    }
    best_.suspect_candidates = extracted_;
    if (best_.detected) return true;
    if (is_vertex_correspondence(best_.correspondence) && best_.fit_rms < budget.copy_fit)
      copy_found_ = true;
    return false;
  }

  /// A vertex correspondence as close as a copy's was found (not detected): synchronising other
  /// candidates cannot find a better copy of the cage.
  bool copy_found() const { return copy_found_; }

  bool have() const { return have_; }
  CageVerdict take() {
    if (!have_) {
      best_.cage_index = rec_.index;
      best_.cage_name = rec_.label.empty() ? rec_.original.name : rec_.label;
      best_.expected = rec_.message;
      best_.extraction.bits_total = rec_.plan.bits;
      best_.extraction.false_alarm_probability = 1.0;
      best_.correspondence = "none";
      best_.reason =
          "no mesh or piece of the suspect has this cage's vertex counts or shape signature";
    }
    best_.suspect_candidates = extracted_;
    return std::move(best_);
  }
  CageVerdict& best() { return best_; }

 private:
  static bool better(const CageVerdict& v, const CageVerdict& b) {
    if (b.correspondence == "none") return v.correspondence != "none";
    return v.correspondence != "none" &&
           v.extraction.false_alarm_probability < b.extraction.false_alarm_probability;
  }
  static nlohmann::json assembly_json(const Assembly& a) {
    nlohmann::json j;
    j["pieces_found"] = a.pieces_found;
    j["pieces"] = a.parts.size();
    j["coverage"] = a.coverage;
    j["signature_error"] = a.error;
    j["anchor_level"] = a.anchor_level;
    j["anchor_mesh"] = a.mesh;
    j["anchor_placement"] = a.placement;
    j["vertices"] = a.topology.num_vertices;
    return j;
  }

  const CageRecord& rec_;
  const AnalysisSource& analysis_;
  const Bytes& key_;
  double threshold_;
  CageVerdict best_;
  bool have_ = false;
  bool copy_found_ = false;
  std::size_t extracted_ = 0;
};

/// What a verdict says when the wall-clock limit ended its search.
std::string time_limit_note(const Deadline& d, std::size_t done, std::size_t of,
                            const std::string& what) {
  return "time limit of " + std::to_string(d.seconds()) + " s reached after " +
         std::to_string(done) + " of " + std::to_string(of) + " " + what;
}

/// Stage 1: whole meshes whose counts allow a vertex correspondence, own index first.
bool whole_meshes(Search& s, const CageRecord& rec, const SuspectScene& scene, Align align,
                  const SceneBudget& b, const Deadline& deadline, const SurfaceSignature& own,
                  const VertexSignature& own_vertices) {
  const Topology& rt = rec.original.topology;
  const double nr = static_cast<double>(rt.num_vertices);
  std::vector<std::pair<double, std::size_t>> order;
  const SignatureTolerance tol;
  for (std::size_t m = 0; m < scene.meshes().size(); ++m) {
    const SuspectScene::Mesh& mesh = scene.meshes()[m];
    const Topology& st = mesh.cage->topology;
    const double ns = static_cast<double>(st.num_vertices);
    const bool same_counts = st.num_vertices == rt.num_vertices && st.num_faces() == rt.num_faces();
    if (!same_counts && (ns < 0.8 * nr || ns > 1.25 * nr)) continue;
    const double d = mesh.has_signature ? signature_distance(mesh.signature, own, tol.cage)
                                        : std::numeric_limits<double>::infinity();
    if (!same_counts && d > b.nearest_signature_distance &&
        !vertex_moments_agree(mesh.vertex_signature, own_vertices))
      continue;
    order.emplace_back(m == rec.index ? -1.0 : (same_counts ? d : d + 1e3), m);
  }
  std::sort(order.begin(), order.end());
  std::size_t done = 0;
  for (const auto& [d, m] : order) {
    if (deadline.passed()) {
      s.best().budget = time_limit_note(deadline, done, order.size(), "whole meshes tried");
      return true;
    }
    ++done;
    const Cage& c = *scene.meshes()[m].cage;
    if (s.consider(c.topology, c.positions, align, false, m, nullptr, b)) return true;
  }
  return false;
}

/// Assemblies of equal coverage, those lying where the cage lies first (same box centre and
/// size within 2 % of its side): a merge that kept the scene's frame holds the cage's own
/// copy there, while the scene's other copies of the shape (three equal pawns) lie elsewhere
/// and would each cost a registration and an extraction before it. Each with whether it lies
/// there.
std::vector<std::pair<const Assembly*, bool>> in_place_first(
    const std::vector<Assembly>& assemblies, const Positions& cage) {
  const BoundingBox box = bounding_box(cage);
  const double tol = 0.02 * box.largest_side();
  auto placed = [&](const Assembly& a) {
    if (a.positions.rows() == 0) return false;
    const BoundingBox ab = bounding_box(a.positions);
    return (ab.center() - box.center()).norm() <= tol &&
           std::abs(ab.largest_side() - box.largest_side()) <= tol;
  };
  std::vector<std::pair<const Assembly*, bool>> order;
  for (const Assembly& a : assemblies) order.emplace_back(&a, placed(a));
  std::stable_sort(order.begin(), order.end(), [](const auto& x, const auto& y) {
    return x.first->coverage > y.first->coverage ||
           (x.first->coverage == y.first->coverage && x.second && !y.second);
  });
  return order;
}

/// Signature distance of a suspect surface to the nearest level of the cage (half-widths).
double level_distance(const SurfaceSignature& s, const std::vector<LevelSignature>& levels) {
  const SignatureTolerance tol;
  double d = std::numeric_limits<double>::infinity();
  for (const LevelSignature& l : levels)
    d = std::min(d,
                 signature_distance(s, l.signature, l.level == "cage" ? tol.cage : tol.subdivided));
  return d;
}

}  // namespace

CageVerdict verify_in_scene(const CageRecord& rec, const AnalysisSource& analysis,
                            const SuspectScene& scene, const Bytes& key, Align align,
                            double threshold, const SceneBudget& b, const Deadline& deadline) {
  Search s(rec, analysis, key, threshold);
  const Cage& ref = rec.original;
  SurfaceSignature own;
  bool own_ok = true;
  try {
    own = surface_signature(ref.topology, ref.positions);
  } catch (const InputError&) {
    own_ok = false;
  }
  const VertexSignature own_vertices = vertex_signature(ref.topology, ref.positions);
  // A whole mesh that is the cage's copy, unmarked: no merge elsewhere can hold a better one
  // (whoever has the unmarked original needs no marked copy to evade).
  if (whole_meshes(s, rec, scene, align, b, deadline, own, own_vertices) || s.copy_found())
    return s.take();

  // Stage 2: the scene's pieces put together (merged, split, placed meshes).
  const Align moved = align == Align::None ? Align::Similarity : align;
  const ReferenceParts parts = reference_parts(ref, b.assemble);
  const std::vector<Assembly> assemblies = assemble(parts, scene.parts(), b.assemble);
  const auto ordered = in_place_first(assemblies, ref.positions);
  for (std::size_t i = 0; i < ordered.size(); ++i) {
    const auto& [a, placed] = ordered[i];
    if (a->whole_mesh) continue;  // the mesh itself, tried in stage 1
    if (deadline.passed()) {
      s.best().budget = time_limit_note(deadline, i, ordered.size(), "assemblies of pieces tried");
      return s.take();
    }
    if (s.consider(a->topology, a->positions, moved, false, a->mesh, a, b)) return s.take();
    // The cage's own copy, unmarked, where the cage lies: the scene's other copies of the shape
    // (elsewhere) are not it. A copy found elsewhere does not end this stage: the scene may have
    // been moved as a whole, and another copy of the shape may come first then.
    if (placed && s.copy_found()) return s.take();
  }
  // The cage's copy was found, not marked: no synchronisation can find a better one.
  if (s.copy_found()) return s.take();

  // Stage 3: synchronisation / resampling of the signature-near candidates.
  std::vector<SyncCandidate> cands;
  if (own_ok) {
    const std::vector<LevelSignature> levels = reference_signatures(ref);
    for (std::size_t m = 0; m < scene.meshes().size(); ++m) {
      const SuspectScene::Mesh& mesh = scene.meshes()[m];
      if (!mesh.has_signature) continue;
      const double d = level_distance(mesh.signature, levels);
      const bool coarser = mesh.cage->num_vertices() < ref.num_vertices();
      if (d <= (coarser ? b.resample_signature_distance : b.sync_signature_distance) ||
          (b.synchronise_single_mesh && scene.meshes().size() == 1))
        cands.push_back({d, m, nullptr});
    }
  }
  // Assemblies are synchronised only when their pieces' signatures agree as closely as a whole
  // mesh's must and they cover most of the cage: the wide signature window of stage 2 lets
  // unrelated pieces through, which costs nothing there and seconds here.
  for (const Assembly& a : assemblies)
    if (!a.whole_mesh && a.coverage >= b.sync_min_coverage &&
        a.error <= (a.topology.num_vertices < ref.num_vertices() ? b.resample_signature_distance
                                                                 : b.sync_signature_distance))
      cands.push_back({a.error + (1.0 - a.coverage), a.mesh, &a});
  std::stable_sort(cands.begin(), cands.end(), [](const SyncCandidate& x, const SyncCandidate& y) {
    return x.distance < y.distance;
  });
  std::size_t done = 0;
  for (const SyncCandidate& c : cands) {
    if (done == b.max_synchronisations) {
      s.best().budget = "work budget: " + std::to_string(done) + " of " +
                        std::to_string(cands.size()) +
                        " candidates synchronised (the rest rank lower by shape signature)";
      break;
    }
    if (deadline.passed()) {
      s.best().budget = time_limit_note(deadline, done, cands.size(), "candidates synchronised");
      break;
    }
    ++done;
    const Cage* whole = c.assembly ? nullptr : scene.meshes()[c.mesh].cage;
    const Topology& t = whole ? whole->topology : c.assembly->topology;
    const Positions& p = whole ? whole->positions : c.assembly->positions;
    // A coarse candidate of a scene is resampled only: were it the cage's level of detail, the
    // resampling would have taken it.
    if (s.consider(t, p, whole ? align : moved, true, c.mesh, c.assembly, b,
                   scene.meshes().size() == 1))
      break;
  }
  const bool tried = s.have();
  CageVerdict v = s.take();
  if (tried && cands.empty() && v.correspondence == "none")
    v.reason =
        (v.reason.empty() ? std::string() : v.reason + "; ") +
        "no mesh or piece of the suspect matches this cage's shape signature (not synchronised)";
  return v;
}

}  // namespace cagemark
