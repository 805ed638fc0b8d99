#pragma once
// Shared by the synchronisation tests (test_sync.cpp, test_sync_reject.cpp): a cage marked with
// the tests' key, pose-free distances, and the verify path for one recorded cage.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "core/prf.h"
#include "pipeline/suspect.h"
#include "pipeline/verify.h"
#include "registration/transform.h"
#include "watermark/mark.h"

namespace cagemark::sync_test {

inline const Bytes kKey = {'s', 'y', 'n', 'c', '-', 't', 'e', 's',
                           't', '-', 'k', 'e', 'y', '-', '0', '1'};

// The reference cage, its plan and a marked copy (k = 32 bits, alpha = 0.005).
struct Marked {
  Cage original;
  Prepared prepared;
  Bits message;
  Cage marked;
};
inline Marked mark(const Cage& c, std::uint64_t seed, std::size_t bits = 32) {
  WatermarkOptions wo;
  wo.bits = bits;
  Marked m{c, prepare_cage(c, wo), Bits(bits), c};
  DetRng r(seed);
  for (auto& b : m.message) b = static_cast<std::uint8_t>(r.next_u64() & 1);
  m.marked.positions = embed_positions(c, m.prepared, m.message, kKey);
  return m;
}

// RMS of a - b over the rows, relative to the bounding-box side of `of`.
inline double rel_rms(const Positions& a, const Positions& b, const Positions& of) {
  return std::sqrt((a - b).rowwise().squaredNorm().mean()) / bounding_box(of).largest_side();
}

// Same, once each set is moved onto `of` by its best similarity (a pose is never part of what a
// suspect can show: it may have been moved).
inline double rel_rms_pose_free(const Positions& a, const Positions& b, const Positions& of) {
  return rel_rms(fit_similarity(a, of).apply(a), fit_similarity(b, of).apply(b), of);
}

// Suspect -> correspondence (the verify path: synchronisation + affine fit) -> extraction.
inline Extraction verify_suspect(const Marked& m, const Cage& suspect,
                                 std::string* method = nullptr) {
  const Correspondence c =
      correspond(m.original, suspect.topology, suspect.positions, Align::Affine);
  if (method) *method = c.method;
  EXPECT_TRUE(c.found) << c.reason;
  if (!c.found) return Extraction{};
  return extract(m.prepared.plan, m.prepared.analysis, c.positions, kKey, m.message);
}

// What `cagemark verify` runs for one recorded cage (verify_cage): synchronisation, the affine
// fit, extraction from the fitted cage and from every alternative map, the false-alarm
// probability corrected for the maps tried.
inline CageVerdict verdict(const Marked& m, const Cage& suspect) {
  CageRecord rec;
  rec.original = m.original;
  rec.plan = m.prepared.plan;
  rec.message = m.message;
  return verify_cage(rec, m.prepared.analysis, suspect.topology, suspect.positions, kKey,
                     Align::Affine, kDefaultThreshold);
}

// A real cage subdivided twice (OpenSubdiv, tags honoured), triangulated, simplified to
// `factor` × its vertex count, relabelled and moved by a random similarity.
inline Cage simplified_moved(const Marked& m, double factor, std::uint64_t seed) {
  const auto target =
      static_cast<std::size_t>(factor * static_cast<double>(m.marked.positions.rows()) + 0.5);
  Cage s = simplify_mesh(triangulate_mesh(subdivide_mesh(m.marked, 2)), target);
  DetRng rng(seed);
  const Reordered r = reorder(s.topology, s.positions, rng);
  s.topology = r.topology;
  s.positions = random_similarity(rng, 1.0).apply(r.positions);
  return s;
}

}  // namespace cagemark::sync_test
