#pragma once
/// \file scene_verify.h
/// Verifying one recorded cage against a whole suspect scene, at a cost that grows with the
/// number of meshes, not with their product:
/// 1. whole meshes that can be the cage's copy by their vertex counts (the same count: a
///    relabelled or moved copy; 80–125 %: Draco, welded — these also by shape signature), the
///    mesh at the cage's own index first, without synchronisation;
/// 2. the scene's connected pieces, put together per recorded cage by shape (scene/assemble.h):
///    merged, split, instanced and re-parented meshes, still without synchronisation;
/// 3. synchronisation (or resampling, for coarser copies) of the candidates whose signature
///    matches a level of the cage, nearest first, within a work budget.
/// Stages 1 and 2 are cheap (milliseconds per candidate) and run in full unless the mark is
/// detected; a vertex correspondence among them whose fit is as close as a copy's skips stage 3:
/// the cage was found, marked or not (an unmarked original is rejected without any
/// synchronisation). A cage that no candidate's signature matches is never synchronised (early
/// rejection).
/// Every extraction counts: the false-alarm probability of the verdict is multiplied by the
/// number of candidates extracted so far (a union bound over what was tried).
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "pipeline/verify.h"
#include "scene/assemble.h"
#include "scene/scene_parts.h"

namespace cagemark {

/// The suspect as the search sees it, built once per verify and shared by the cages' searches
/// (thread-safe: the pieces are built on first use).
class SuspectScene {
 public:
  struct Mesh {
    const Cage* cage = nullptr;
    std::vector<Placement> placements;
    bool has_signature = false;
    SurfaceSignature signature;
    VertexSignature vertex_signature;
  };
  explicit SuspectScene(std::vector<Mesh> meshes);
  const std::vector<Mesh>& meshes() const { return meshes_; }
  /// Every connected piece of every placed mesh (built on the first call).
  const SceneParts& parts() const;

 private:
  std::vector<Mesh> meshes_;
  mutable std::once_flag once_;
  mutable std::unique_ptr<SceneParts> parts_;
};

/// A shared wall-clock limit (none when `seconds` <= 0).
class Deadline {
 public:
  explicit Deadline(double seconds = 0);
  bool passed() const;
  double seconds() const { return seconds_; }

 private:
  double seconds_ = 0;
  std::chrono::steady_clock::time_point end_;
};

/// The recorded cage's spectral analysis, computed on first use: a cage no candidate reaches
/// extraction for is rejected without its basis (most of an unrelated scene's cost otherwise).
using AnalysisSource = std::function<const CageAnalysis&()>;

CageVerdict verify_in_scene(const CageRecord& rec, const AnalysisSource& analysis,
                            const SuspectScene& scene, const Bytes& key, Align align,
                            double threshold, const SceneBudget& budget, const Deadline& deadline);

}  // namespace cagemark
