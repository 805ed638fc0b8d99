#include "sync/vertex_match.h"

#include <algorithm>
#include <limits>
#include "sync/fit.h"

#include <cmath>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace cagemark {

VertexMatch mutual_nearest(const Positions& samples, const PointIndex& suspect_index, double ratio) {
  const auto K = static_cast<std::size_t>(samples.rows());
  VertexMatch m;
  m.targets = samples;
  m.used.assign(K, 0);
  if (K == 0) return m;
  const PointIndex sample_index(samples);
  const Positions& sv = suspect_index.points();
  std::vector<PointIndex::Neighbour> nb(K);
  std::vector<std::uint8_t> mutual(K, 0);
  // Slots are written independently, so the result does not depend on the thread count.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, K, 256), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t k = r.begin(); k != r.end(); ++k) {
      const auto two = suspect_index.nearest_k(samples.row(static_cast<Eigen::Index>(k)).transpose(), 2);
      nb[k] = two.front();
      // Ratio test: a sample about halfway between two suspect vertices is ambiguous (the cage
      // may have slid there); leave it out until the fit brings it close to one of them.
      if (two.size() == 2 && !(two[0].squared_distance < ratio * ratio * two[1].squared_distance)) continue;
      const auto back = sample_index.nearest(sv.row(nb[k].index).transpose());
      mutual[k] = back.index == k;
    }
  });
  double sum2 = 0;
  std::size_t used = 0;
  for (std::size_t k = 0; k < K; ++k) {
    if (!mutual[k]) continue;
    m.used[k] = 1;
    m.targets.row(static_cast<Eigen::Index>(k)) = sv.row(nb[k].index);
    sum2 += nb[k].squared_distance;
    ++used;
  }
  m.fraction = static_cast<double>(used) / static_cast<double>(K);
  m.rms = used ? std::sqrt(sum2 / static_cast<double>(used)) : 0.0;
  return m;
}

double median_spacing(const Positions& points) {
  if (points.rows() < 2) return 0;
  const PointIndex index(points);
  std::vector<double> d(static_cast<std::size_t>(points.rows()));
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const auto nb = index.nearest_k(points.row(i).transpose(), 2);
    d[static_cast<std::size_t>(i)] = std::sqrt(nb.back().squared_distance);
  }
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

namespace {

// Unique neighbours of every vertex (CSR) from triangles.
struct Adjacency {
  std::vector<std::uint32_t> offset, list;
  Adjacency(std::size_t nv, const std::vector<std::array<std::uint32_t, 3>>& tris) {
    std::vector<std::uint64_t> pairs;
    pairs.reserve(6 * tris.size());
    for (const auto& t : tris)
      for (int k = 0; k < 3; ++k) {
        const std::uint64_t a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
        pairs.push_back(a << 32 | b);
        pairs.push_back(b << 32 | a);
      }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    offset.assign(nv + 1, 0);
    for (auto p : pairs) ++offset[(p >> 32) + 1];
    for (std::size_t v = 0; v < nv; ++v) offset[v + 1] += offset[v];
    list.resize(pairs.size());
    for (std::size_t i = 0; i < pairs.size(); ++i) list[i] = static_cast<std::uint32_t>(pairs[i] & 0xffffffffu);
  }
};

}  // namespace

namespace {

std::vector<std::uint32_t> propagate(const Positions& refined, const Adjacency& ra, const Positions& suspect,
                                     const Adjacency& sa, const VertexMatch& seeds, const PointIndex& suspect_index) {
  const auto K = static_cast<std::size_t>(refined.rows());
  const auto V = static_cast<std::size_t>(suspect.rows());
  std::vector<std::uint32_t> r2s(K, kNoMatch), s2r(V, kNoMatch);
  std::vector<std::uint32_t> queue;
  for (std::size_t k = 0; k < K; ++k) {
    if (!seeds.used[k]) continue;
    const auto s = suspect_index.nearest(seeds.targets.row(static_cast<Eigen::Index>(k)).transpose()).index;
    if (s2r[s] != kNoMatch) continue;
    r2s[k] = s;
    s2r[s] = static_cast<std::uint32_t>(k);
    queue.push_back(static_cast<std::uint32_t>(k));
  }
  // Breadth-first from every seed at once (queue order = seed order: deterministic).
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::uint32_t r = queue[head], s = r2s[r];
    for (std::uint32_t i = ra.offset[r]; i < ra.offset[r + 1]; ++i) {
      const std::uint32_t r2 = ra.list[i];
      if (r2s[r2] != kNoMatch) continue;
      const Eigen::RowVector3d step = refined.row(r2) - refined.row(r);
      const Eigen::RowVector3d predicted = suspect.row(s) + step;
      double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
      std::uint32_t best = kNoMatch;
      // Over all neighbours, matched or not: if the nearest one is taken, r' is not clear yet.
      for (std::uint32_t j = sa.offset[s]; j < sa.offset[s + 1]; ++j) {
        const std::uint32_t s2 = sa.list[j];
        const double d = (suspect.row(s2) - predicted).squaredNorm();
        if (d < d1) {
          d2 = d1;
          d1 = d;
          best = s2;
        } else if (d < d2) {
          d2 = d;
        }
      }
      if (best == kNoMatch || s2r[best] != kNoMatch || !(d1 < 0.25 * d2) || !(d1 < 0.0625 * step.squaredNorm()))
        continue;
      r2s[r2] = best;
      s2r[best] = r2;
      queue.push_back(r2);
    }
  }
  return r2s;
}

}  // namespace

std::vector<std::uint32_t> propagate_matches(const Positions& refined,
                                             const std::vector<std::array<std::uint32_t, 3>>& refined_triangles,
                                             const Positions& suspect,
                                             const std::vector<std::array<std::uint32_t, 3>>& suspect_triangles,
                                             const VertexMatch& seeds, const PointIndex& suspect_index) {
  const Adjacency ra(static_cast<std::size_t>(refined.rows()), refined_triangles);
  const Adjacency sa(static_cast<std::size_t>(suspect.rows()), suspect_triangles);
  return propagate(refined, ra, suspect, sa, seeds, suspect_index);
}

namespace {

// Another implementation may refine most vertices alike but some by other rules (OpenMesh's
// Catmull-Clark puts a boundary vertex at (4v + a + b) / 6 and knows no corners; tools that drop
// some tags): the vertex set then coincides except there. Refits on the grown pairs recover the
// cage from the vertices that do coincide; accepted when at least 3/4 of all rows coincide
// (within 3 × the median pair distance) after the annealing rounds.
//
// Iteratively reweighted: every grown pair keeps the weight 1 / (1 + (d / c)^2) (Cauchy), with
// c = 3 × the median pair distance but not below a floor that halves from 10 % of the vertex
// spacing over the first rounds. A hard cut (as here before) strands the cage vertices whose rows
// all start off: they keep their wrong place and their rows stay off (the OpenMesh rook at one
// level: 57 % of the rows exact, the rest stuck). Down-weighted rows still move such vertices,
// while the rows of foreign rules weigh next to nothing once the rest coincide.
void refit_matched(const SparseRows& rows, const Adjacency& ra, const Adjacency& sa, const Positions& suspect,
                   const PointIndex& suspect_index, CageSolver& solver, double max_rms_ratio, VertexFit& f) {
  constexpr double kRatio = 0.5;
  constexpr int kAnneal = 8, kRounds = 12;
  const auto K = static_cast<std::size_t>(rows.rows());
  SampleTargets t;
  t.forms.assign(K, Eigen::Matrix3d::Zero());
  // Pairs grown over the edges from the mutually nearest seeds (as in fit_to_vertices): where the
  // vertex spacing is finer than the cage's error, plain nearest pairs would be wrong pairs.
  // d[k] < 0: row k unpaired. Returns the median pair distance.
  auto grown_pairs = [&](const Positions& X, std::vector<double>& d, Positions& targets) {
    const std::vector<std::uint32_t> grown =
        propagate(X, ra, suspect, sa, mutual_nearest(X, suspect_index, kRatio), suspect_index);
    targets = X;
    d.assign(K, -1.0);
    std::vector<double> sorted;
    for (std::size_t k = 0; k < K; ++k) {
      if (grown[k] == kNoMatch) continue;
      targets.row(static_cast<Eigen::Index>(k)) = suspect.row(grown[k]);
      d[k] = (X.row(static_cast<Eigen::Index>(k)) - suspect.row(grown[k])).norm();
      sorted.push_back(d[k]);
    }
    if (sorted.empty()) return -1.0;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    return sorted[sorted.size() / 2];
  };
  Positions cage = f.cage, targets;
  std::vector<double> d;
  double last_kept = 0;
  for (int round = 0; round < kRounds; ++round) {
    const double median = grown_pairs(rows * cage, d, t.points);
    if (median < 0) break;
    const double floor = round < kAnneal ? 0.1 * f.spacing / static_cast<double>(1 << round) : 0.0;
    const double c = std::max({3.0 * median, floor, 1e-9 * f.spacing});
    for (std::size_t k = 0; k < K; ++k) {
      const double w = d[k] < 0 ? 0.0 : 1.0 / (1.0 + (d[k] / c) * (d[k] / c));
      t.forms[k] = w * Eigen::Matrix3d::Identity();
    }
    cage = solver.solve(t, cage, 1e-6);
    ++f.rounds;
    const double after = grown_pairs(rows * cage, d, targets);
    if (after < 0) break;
    const double tau = std::max(3.0 * after, 1e-9 * f.spacing);
    std::size_t kept = 0;
    double sum2 = 0;
    for (std::size_t k = 0; k < K; ++k)
      if (d[k] >= 0 && d[k] <= tau) {
        ++kept;
        sum2 += d[k] * d[k];
      }
    const double kept_fraction = static_cast<double>(kept) / static_cast<double>(K);
    const double kept_rms = kept ? std::sqrt(sum2 / static_cast<double>(kept)) : 0.0;
    f.rms.push_back(kept_rms);
    if (round >= kAnneal && kept_fraction >= 0.75 && kept_rms <= max_rms_ratio * f.spacing) {
      f.cage = cage;
      f.accepted = true;
      f.fraction = kept_fraction;
      return;
    }
    // Past the annealing, a share that no longer grows will not reach 3/4.
    if (round >= kAnneal && kept_fraction < last_kept + 0.002) return;
    last_kept = kept_fraction;
  }
}

// The hard-trimmed refits (the first version of the above, kept as its fallback: where the
// foreign rules move most rows a little, e.g. plain-Python Catmull-Clark with the creases
// dropped, the reweighted refit keeps under 3/4 of the rows while this one closes): up to four
// refits on the mutually nearest pairs within 3 × their median distance; accepted when at least
// 3/4 of all rows remain and the refit's RMS on them is within `max_rms_ratio` of the spacing.
void trim_matched(const SparseRows& rows, const PointIndex& suspect_index, CageSolver& solver, double max_rms_ratio,
                  VertexFit& f) {
  const auto K = static_cast<std::size_t>(rows.rows());
  SampleTargets t;
  t.forms.assign(K, Eigen::Matrix3d::Zero());
  Positions cage = f.cage;
  for (int round = 0; round < 4; ++round) {
    const Positions X = rows * cage;
    const VertexMatch m = mutual_nearest(X, suspect_index);
    std::vector<double> d;
    for (std::size_t k = 0; k < K; ++k)
      if (m.used[k]) d.push_back((X.row(static_cast<Eigen::Index>(k)) - m.targets.row(static_cast<Eigen::Index>(k))).norm());
    if (d.empty()) return;
    std::vector<double> sorted = d;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double tau = std::max(3.0 * sorted[sorted.size() / 2], 1e-9 * f.spacing);
    t.points = X;
    std::size_t kept = 0;
    for (std::size_t k = 0, j = 0; k < K; ++k) {
      const bool keep = m.used[k] && d[j] <= tau;
      if (m.used[k]) ++j;
      if (keep) t.points.row(static_cast<Eigen::Index>(k)) = m.targets.row(static_cast<Eigen::Index>(k));
      t.forms[k] = keep ? Eigen::Matrix3d(Eigen::Matrix3d::Identity()) : Eigen::Matrix3d(Eigen::Matrix3d::Zero());
      kept += keep;
    }
    cage = solver.solve(t, cage, 1e-6);
    ++f.rounds;
    const Positions Y = rows * cage;
    double sum2 = 0;
    for (std::size_t k = 0; k < K; ++k)
      if (t.forms[k](0, 0) > 0)
        sum2 += (Y.row(static_cast<Eigen::Index>(k)) - t.points.row(static_cast<Eigen::Index>(k))).squaredNorm();
    const double kept_fraction = static_cast<double>(kept) / static_cast<double>(K);
    const double kept_rms = kept ? std::sqrt(sum2 / static_cast<double>(kept)) : 0.0;
    f.rms.push_back(kept_rms);
    if (kept && kept_fraction >= 0.75 && kept_rms <= max_rms_ratio * f.spacing) {
      f.cage = cage;
      f.accepted = true;
      f.fraction = kept_fraction;
      return;
    }
  }
}

// Reweighted refits, then the hard-trimmed ones from the same start.
void refit_both(const SparseRows& rows, const Adjacency& ra, const Adjacency& sa, const Positions& suspect,
                const PointIndex& suspect_index, CageSolver& solver, double max_rms_ratio, VertexFit& f) {
  refit_matched(rows, ra, sa, suspect, suspect_index, solver, max_rms_ratio, f);
  if (!f.accepted) trim_matched(rows, suspect_index, solver, max_rms_ratio, f);
}

}  // namespace

VertexFit fit_to_vertices(const SparseRows& rows, const std::vector<std::array<std::uint32_t, 3>>& refined_triangles,
                          const Positions& start, const Positions& suspect,
                          const std::vector<std::array<std::uint32_t, 3>>& suspect_triangles,
                          const PointIndex& suspect_index, int max_rounds, double min_fraction,
                          double max_rms_ratio, bool refit) {
  constexpr double kRatio = 0.5;
  VertexFit f;
  f.cage = start;
  const auto K = static_cast<std::size_t>(rows.rows());
  const Adjacency ra(K, refined_triangles), sa(static_cast<std::size_t>(suspect.rows()), suspect_triangles);
  CageSolver solver(rows);
  SampleTargets t;
  t.forms.assign(K, Eigen::Matrix3d::Zero());
  std::size_t last_matched = 0;
  double last_rms = std::numeric_limits<double>::infinity();
  VertexMatch vm;
  for (int round = 0; round < max_rounds; ++round) {
    const Positions X = rows * f.cage;
    const VertexMatch seeds = mutual_nearest(X, suspect_index, kRatio);
    if (seeds.fraction < 0.02) break;  // nothing to grow from: not this suspect's vertex set
    const std::vector<std::uint32_t> r2s = propagate(X, ra, suspect, sa, seeds, suspect_index);
    t.points = X;
    std::size_t matched = 0;
    for (std::size_t k = 0; k < K; ++k) {
      const bool m = r2s[k] != kNoMatch;
      if (m) t.points.row(static_cast<Eigen::Index>(k)) = suspect.row(r2s[k]);
      t.forms[k] = m ? Eigen::Matrix3d(Eigen::Matrix3d::Identity()) : Eigen::Matrix3d(Eigen::Matrix3d::Zero());
      matched += m;
    }
    f.cage = solver.solve(t, f.cage, 1e-6);
    ++f.rounds;
    vm = mutual_nearest(rows * f.cage, suspect_index);
    f.rms.push_back(vm.rms);
    // Not this suspect's vertex set (a remesh with about as many vertices): stop early.
    if (vm.fraction < 0.5 * min_fraction) break;
    const bool settled = matched <= last_matched && vm.rms >= 0.99 * last_rms;
    last_matched = matched;
    last_rms = vm.rms;
    if (settled || vm.rms == 0) break;
  }
  f.fraction = vm.fraction;
  f.spacing = median_spacing(rows * f.cage);
  f.accepted = f.rounds > 0 && vm.fraction >= min_fraction && vm.rms <= max_rms_ratio * f.spacing;
  if (refit && !f.accepted && f.rounds > 0 && vm.fraction >= min_fraction)
    refit_both(rows, ra, sa, suspect, suspect_index, solver, max_rms_ratio, f);
  return f;
}

void refit_vertices(const SparseRows& rows, const std::vector<std::array<std::uint32_t, 3>>& refined_triangles,
                    const Positions& suspect, const std::vector<std::array<std::uint32_t, 3>>& suspect_triangles,
                    const PointIndex& suspect_index, double min_fraction, double max_rms_ratio, VertexFit& f) {
  if (f.accepted || f.rounds == 0 || f.fraction < min_fraction) return;
  const auto K = static_cast<std::size_t>(rows.rows());
  const Adjacency ra(K, refined_triangles), sa(static_cast<std::size_t>(suspect.rows()), suspect_triangles);
  CageSolver solver(rows);
  refit_both(rows, ra, sa, suspect, suspect_index, solver, max_rms_ratio, f);
}

SubsetFit fit_vertex_subset(const SparseRows& rows, const Positions& start, const Positions& suspect,
                            double min_fraction, double min_redundancy, double max_rms_ratio) {
  // Pairing radius: 0.6 of the spacing, x 0.75 per round down to 0.1 (round kAnneal on); the
  // solves are held towards the start (λ = 1e-2 of the mean diagonal) while it shrinks, so that
  // the wrong pairs of the first rounds cannot carry the cage away, then solved exactly (1e-9,
  // kReweight Cauchy reweightings) until the pairing stops changing (at most kSettle more
  // rounds). kExact: the residual (share of the spacing) counted as exact; kEvidence: exact
  // pairs per control point that accept a fit by themselves (3n unknowns fit up to n pairs of
  // any vertex set exactly).
  constexpr int kAnneal = 7, kSettle = 4, kReweight = 6;
  constexpr double kCauchy = 2e-3, kExact = 1e-4, kEvidence = 1.5, kSettleShare = 0.85;
  SubsetFit f;
  f.cage = start;
  const auto V = static_cast<std::size_t>(suspect.rows());
  const auto n = static_cast<double>(start.rows());
  if (V == 0 || rows.rows() < 2 || static_cast<double>(V) <= min_redundancy * n) return f;
  f.spacing = median_spacing(rows * start);
  if (!(f.spacing > 0)) return f;
  std::vector<std::uint32_t> pair_row;  // per suspect vertex: its refined row, kNoMatch if none
  SparseRows sub;
  SampleTargets t;
  for (int round = 0; round < kAnneal + kSettle; ++round) {
    const Positions X = rows * f.cage;
    const PointIndex refined(X);
    const double radius = std::max(0.6 * std::pow(0.75, round), 0.1) * f.spacing;
    // The nearest refined vertex of every suspect vertex, within the radius and nearer than
    // 0.8 x the second nearest; a row claimed twice goes to the nearer (then the first) vertex.
    std::vector<std::uint32_t> r(V, kNoMatch);
    std::vector<double> dist(V, 0);
    std::vector<std::uint32_t> owner(static_cast<std::size_t>(X.rows()), kNoMatch);
    for (std::size_t i = 0; i < V; ++i) {
      const auto nb = refined.nearest_k(suspect.row(static_cast<Eigen::Index>(i)).transpose(), 2);
      const double d1 = std::sqrt(nb[0].squared_distance);
      const double d2 = nb.size() > 1 ? std::sqrt(nb[1].squared_distance) : std::numeric_limits<double>::infinity();
      if (!(d1 < radius && d1 < 0.8 * d2)) continue;
      dist[i] = d1;
      std::uint32_t& o = owner[nb[0].index];
      if (o != kNoMatch && dist[o] <= d1) continue;
      if (o != kNoMatch) r[o] = kNoMatch;
      o = static_cast<std::uint32_t>(i);
      r[i] = nb[0].index;
    }
    if (round > kAnneal && r == pair_row) break;  // settled: the last (exact) solve stands
    pair_row = r;
    std::vector<std::size_t> used;
    for (std::size_t i = 0; i < V; ++i)
      if (r[i] != kNoMatch) used.push_back(i);
    f.pairs = used.size();
    // Given up below 0.6 of the suspect's vertices after one solve and below 0.85 (kSettleShare)
    // after two and past the annealing (the radius no longer grows there). Measured: the candidates
    // that closed (the helmet's and the Loop cage's, simplified to 1.3x and 3x, moved or not,
    // OpenSubdiv's and OpenMesh's) paired 0.91-1.0 of the vertices after one solve and
    // 0.99-1.0 after two; those that did not close at most 0.76 and 0.83 (the rook and the
    // bishop at 3x, tried with a first bound of 4x the cage's vertices: their surface fits slide
    // by more than a spacing; wrong levels 0.29-0.92 after two: the acceptance tells those).
    // Each hopeless candidate then costs three pairings instead of up to eleven (the rook at 3x:
    // 650 ms of its 1.4 s verify before). The prior holds the control points that the first
    // rounds' few pairs do not reach.
    const double share = static_cast<double>(used.size()) / static_cast<double>(V);
    if (used.empty() || (round == 1 && share < 0.6) || (round == 2 && share < 0.85) ||
        (round >= kAnneal && share < kSettleShare))
      break;
    std::vector<Eigen::Triplet<double>> trip;
    for (std::size_t k = 0; k < used.size(); ++k)
      for (SparseRows::InnerIterator it(rows, r[used[k]]); it; ++it)
        trip.emplace_back(static_cast<Eigen::Index>(k), it.col(), it.value());
    sub = SparseRows(static_cast<Eigen::Index>(used.size()), rows.cols());
    sub.setFromTriplets(trip.begin(), trip.end());
    t.points.resize(static_cast<Eigen::Index>(used.size()), 3);
    for (std::size_t k = 0; k < used.size(); ++k)
      t.points.row(static_cast<Eigen::Index>(k)) = suspect.row(static_cast<Eigen::Index>(used[k]));
    t.forms.assign(used.size(), Eigen::Matrix3d::Identity());
    CageSolver solver(sub);
    f.cage = solver.solve(t, start, round < kAnneal ? 1e-2 : 1e-9);
    Eigen::VectorXd e = (sub * f.cage - t.points).rowwise().norm();
    // The exact solves are reweighted (Cauchy, scale kCauchy x the spacing): with 3n unknowns
    // a wrong pair is largely absorbed by bending the cage, which spreads its error over the
    // right ones (the helmet at 3x, one pose: median 1.3e-4 of the spacing, 90 % 8e-3, max
    // 0.09); weighted down, it leaves them exact, and stands out for the next pairing. Pairs
    // off by another implementation's rules (OpenMesh's boundary) keep a small weight and
    // still hold the control points nothing else holds.
    for (int pass = 0; round >= kAnneal && pass < kReweight; ++pass) {
      for (std::size_t k = 0; k < used.size(); ++k) {
        const double u = e(static_cast<Eigen::Index>(k)) / (kCauchy * f.spacing);
        t.forms[k] = Eigen::Matrix3d::Identity() / (1 + u * u);
      }
      f.cage = solver.solve(t, start, 1e-9);
      e = (sub * f.cage - t.points).rowwise().norm();
    }
    f.rms = std::sqrt(e.squaredNorm() / static_cast<double>(e.size()));
    std::vector<double> sorted(e.data(), e.data() + e.size());
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    f.median = sorted[sorted.size() / 2];
    f.exact = static_cast<std::size_t>((e.array() <= kExact * f.spacing).count());
    ++f.rounds;
  }
  f.fraction = static_cast<double>(f.pairs) / static_cast<double>(V);
  f.exact_evidence = static_cast<double>(f.exact) > kEvidence * n;
  f.accepted = f.rounds > kAnneal && static_cast<double>(f.pairs) > min_redundancy * n &&
               ((f.fraction >= min_fraction && f.median <= max_rms_ratio * f.spacing) || f.exact_evidence);
  return f;
}

VertexFit fit_in_order(const SparseRows& rows, const Positions& start, const Positions& suspect, double max_rms,
                       double prior) {
  VertexFit f;
  f.cage = start;
  if (rows.rows() != suspect.rows()) return f;
  const auto K = static_cast<std::size_t>(rows.rows());
  SampleTargets t;
  t.points = suspect;
  t.forms.assign(K, Eigen::Matrix3d::Identity());
  CageSolver solver(rows);
  f.cage = solver.solve(t, start, 1e-9);
  double rms = std::sqrt((rows * f.cage - suspect).rowwise().squaredNorm().mean());
  ++f.rounds;
  f.rms.push_back(rms);
  // Noise in the vertices: the Gaussian prior of the mark's size (see FitOptions::prior_amplitude)
  // keeps it out of the cage's high frequencies, which subdivision damps and a plain solve amplifies.
  const double sigma = rms / std::sqrt(3.0);
  if (prior > 0 && sigma > 1e-6 * prior) {
    f.cage = solver.resolve(start, 1e-9, (sigma / prior) * (sigma / prior));
    rms = std::sqrt((rows * f.cage - suspect).rowwise().squaredNorm().mean());
    ++f.rounds;
    f.rms.push_back(rms);
  }
  f.fraction = 1;
  f.spacing = 0;
  f.accepted = rms <= max_rms;
  return f;
}

}  // namespace cagemark
