#include "scene/scene_parts.h"

#include <algorithm>

namespace cagemark {

Positions placed(const Positions& p, const Placement& m) {
  Positions out(p.rows(), 3);
  const Eigen::Matrix3d a = m.topLeftCorner<3, 3>();
  const Eigen::RowVector3d t = m.topRightCorner<3, 1>().transpose();
  out = (p * a.transpose()).rowwise() + t;
  return out;
}

SceneParts::SceneParts(const std::vector<SceneMeshView>& meshes, std::size_t max_placements) {
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const SceneMeshView& view = meshes[m];
    std::vector<Part> pieces = split_parts(*view.topology, *view.positions);
    const std::size_t np =
        std::max<std::size_t>(1, std::min(view.placements.size(), max_placements));
    for (std::size_t k = 0; k < np; ++k) {
      for (const Part& piece : pieces) {
        ScenePart sp;
        sp.mesh = m;
        sp.placement = k;
        sp.part = piece;
        if (!view.placements.empty())
          sp.part.positions = placed(piece.positions, view.placements[k]);
        sp.shape = part_shape(sp.part.topology, sp.part.positions);
        parts_.push_back(std::move(sp));
      }
    }
  }
  for (std::size_t i = 0; i < parts_.size(); ++i) {
    if (parts_[i].shape.has_signature) by_first_.push_back(i);
    ++per_placement_[{parts_[i].mesh, parts_[i].placement}];
  }
  if (!parts_.empty()) {
    Positions c(static_cast<Eigen::Index>(parts_.size()), 3);
    for (std::size_t i = 0; i < parts_.size(); ++i)
      c.row(static_cast<Eigen::Index>(i)) = parts_[i].shape.centroid.transpose();
    centroids_ = std::make_unique<PointIndex>(c);
  }
  std::sort(by_first_.begin(), by_first_.end(), [&](std::size_t a, std::size_t b) {
    return parts_[a].shape.signature.f[0] < parts_[b].shape.signature.f[0];
  });
}

std::vector<NearPart> SceneParts::near(const SurfaceSignature& s,
                                       const std::array<double, kSignatureDims>& hw,
                                       double max_distance) const {
  const double lo = s.f[0] - max_distance * hw[0], hi = s.f[0] + max_distance * hw[0];
  auto first =
      std::lower_bound(by_first_.begin(), by_first_.end(), lo,
                       [&](std::size_t i, double v) { return parts_[i].shape.signature.f[0] < v; });
  std::vector<NearPart> out;
  for (auto it = first; it != by_first_.end() && parts_[*it].shape.signature.f[0] <= hi; ++it) {
    const double d = signature_distance(parts_[*it].shape.signature, s, hw);
    if (d <= max_distance) out.push_back({*it, d});
  }
  std::sort(out.begin(), out.end(), [](const NearPart& a, const NearPart& b) {
    return a.distance < b.distance || (a.distance == b.distance && a.part < b.part);
  });
  return out;
}

std::vector<std::size_t> SceneParts::within(const Eigen::Vector3d& centre, double radius) const {
  std::vector<std::size_t> out;
  if (!centroids_) return out;
  for (const PointIndex::Neighbour& n : centroids_->within(centre, radius)) out.push_back(n.index);
  std::sort(out.begin(), out.end());
  return out;
}

std::size_t SceneParts::pieces_of(std::size_t mesh, std::size_t placement) const {
  const auto it = per_placement_.find({mesh, placement});
  return it == per_placement_.end() ? 0 : it->second;
}

}  // namespace cagemark
