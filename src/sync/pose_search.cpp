#include "sync/pose_search.h"

#include <cmath>
#include <limits>

#include "registration/icp.h"
#include "registration/initial_pose.h"

namespace cagemark {

namespace {
// Registration poses whose ICP score is within this factor of the best are all returned (and
// tried by the surface fit).
constexpr double kAlternativeRatio = 1.25;
}  // namespace

// Step 2: suspect → reference pose against one candidate surface. The suspect is first
// brought to the reference's centroid and RMS radius (no rotation), so the identity start only
// has a rotation left to find whatever the suspect's translation and scale. The identity and the
// principal-axes starts settle unmoved and most moved suspects; the full moment search (sign
// flips, sweeps for symmetric shapes) runs unless the identity start fits to within `accept`. A pose
// counts only with a plausible scale: trimmed ICP with scale can shrink the suspect onto a few
// target points, where its RMS (in the target's units) is tiny too.
std::vector<Similarity> initial_registration(const Positions& moving, const Positions& fixed, double accept) {
  const Moments mm = moments_of(moving), mf = moments_of(fixed);
  Similarity pre;
  if (mm.rms_radius > 0 && mf.rms_radius > 0) {
    pre.s = mf.rms_radius / mm.rms_radius;
    pre.t = mf.centroid - pre.s * mm.centroid;
  }
  const Positions normalised = pre.apply(moving);
  auto plausible = [&](const Similarity& t) { return t.s > 0.5 && t.s < 2.0; };
  // RMS in the suspect's (normalised) units: comparable between poses of any scale.
  auto score = [&](const IcpResult& r) {
    return plausible(r.transform) ? r.rms / r.transform.s : std::numeric_limits<double>::infinity();
  };
  IcpOptions search;
  search.tolerance = 1e-7;  // the fit refines the pose further; no need to creep to 1e-10
  IcpOptions quick = search;
  quick.try_sign_flips = false;
  const IcpResult r = align_icp(normalised, fixed, quick);
  // Only an unmoved (or merely shifted and scaled) suspect settles within 10° of the identity
  // (from the identity or the unflipped principal-axes start, which then land in one basin): a
  // turned one may sit in a near-symmetric basin that fits as well (a wrong turn about the axis
  // of a surface of revolution leaves a small RMS), so any other pose gets the full search.
  constexpr double kTenDegrees = 10.0 * 3.14159265358979323846 / 180.0;
  if (plausible(r.transform) && r.rms <= accept && rotation_angle(r.transform.R) < kTenDegrees)
    return {compose(r.transform, pre)};
  // The full search also returns the distinct poses that fit nearly as well: a surface can be
  // symmetric where its cage is not (the cage's vertices fall between each other's images), and
  // point distances cannot tell those poses apart. The surface fit decides (step 5).
  search.alternative_ratio = kAlternativeRatio;
  const IcpResult full = align_icp(normalised, fixed, search);
  std::vector<Similarity> poses;
  const bool full_wins = score(full) < score(r) || !plausible(r.transform);
  poses.push_back(compose(full_wins ? full.transform : r.transform, pre));
  for (const auto& alt : full.alternatives)
    if (plausible(alt.transform)) poses.push_back(compose(alt.transform, pre));
  return poses;
}

}  // namespace cagemark
