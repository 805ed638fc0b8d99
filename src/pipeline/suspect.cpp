#include "pipeline/suspect.h"

#include "core/error.h"
#include "registration/correspondence.h"
#include "registration/icp.h"
#include "registration/transform.h"

namespace cagemark {

const char* align_name(Align a) {
  switch (a) {
    case Align::None: return "none";
    case Align::Similarity: return "similarity";
    case Align::Affine: return "affine";
  }
  return "?";
}

Align parse_align(const std::string& s) {
  if (s == "none") return Align::None;
  if (s == "similarity") return Align::Similarity;
  if (s == "affine") return Align::Affine;
  throw UsageError("unknown --align '" + s + "' (expected none, similarity or affine)");
}

namespace {

Positions global_fit(const Positions& suspect, const Positions& reference, Align align) {
  switch (align) {
    case Align::None: return suspect;
    case Align::Similarity: return fit_similarity(suspect, reference).apply(suspect);
    case Align::Affine: return fit_affine(suspect, reference).apply(suspect);
  }
  return suspect;
}

}  // namespace

Correspondence correspond(const Cage& reference, const Topology& st, const Positions& sp,
                          Align align) {
  Correspondence c;
  const Topology& rt = reference.topology;
  Positions ordered;
  if (st == rt) {
    c.method = "identity";
    ordered = sp;
  } else if (st.num_vertices == rt.num_vertices && st.num_faces() == rt.num_faces() &&
             st.face_vertices.size() == rt.face_vertices.size()) {
    // Same counts, other labels: undo the pose without correspondence first, then match.
    IcpResult icp = align_icp(sp, reference.positions);
    Positions aligned = icp.transform.apply(sp);
    std::vector<std::uint32_t> map = match_vertices(rt, reference.positions, st, aligned);
    if (map.empty()) {
      c.reason = "suspect has the reference's vertex and face counts but no consistent vertex "
                 "correspondence was found";
      return c;
    }
    ordered.resize(static_cast<Eigen::Index>(rt.num_vertices), 3);
    for (std::size_t i = 0; i < map.size(); ++i)
      ordered.row(static_cast<Eigen::Index>(i)) = sp.row(static_cast<Eigen::Index>(map[i]));
    c.method = "registration";
    // A relabelled suspect has necessarily been through another tool: always undo its pose.
    if (align == Align::None) align = Align::Similarity;
  } else {
    c.reason = "suspect has " + std::to_string(st.num_vertices) + " vertices and " +
               std::to_string(st.num_faces()) + " faces, the reference cage " +
               std::to_string(rt.num_vertices) + " and " + std::to_string(rt.num_faces()) +
               ": a different topology (a subdivided or remeshed suspect needs synchronisation)";
    return c;
  }
  c.positions = global_fit(ordered, reference.positions, align);
  const double side = bounding_box(reference.positions).largest_side();
  c.fit_rms = std::sqrt((c.positions - reference.positions).rowwise().squaredNorm().mean()) / side;
  c.found = true;
  return c;
}

}  // namespace cagemark
