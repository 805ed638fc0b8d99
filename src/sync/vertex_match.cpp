#include "sync/vertex_match.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "sync/fit.h"

namespace cagemark {

VertexMatch mutual_nearest(const Positions& samples, const PointIndex& suspect_index,
                           double ratio) {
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
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, K, 256), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k != r.end(); ++k) {
          const auto two =
              suspect_index.nearest_k(samples.row(static_cast<Eigen::Index>(k)).transpose(), 2);
          nb[k] = two.front();
          // Ratio test: a sample about halfway between two suspect vertices is ambiguous (the cage
          // may have slid there); leave it out until the fit brings it close to one of them.
          if (two.size() == 2 &&
              !(two[0].squared_distance < ratio * ratio * two[1].squared_distance))
            continue;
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
        const std::uint64_t a = t[static_cast<std::size_t>(k)],
                            b = t[static_cast<std::size_t>((k + 1) % 3)];
        pairs.push_back(a << 32 | b);
        pairs.push_back(b << 32 | a);
      }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    offset.assign(nv + 1, 0);
    for (auto p : pairs) ++offset[(p >> 32) + 1];
    for (std::size_t v = 0; v < nv; ++v) offset[v + 1] += offset[v];
    list.resize(pairs.size());
    for (std::size_t i = 0; i < pairs.size(); ++i)
      list[i] = static_cast<std::uint32_t>(pairs[i] & 0xffffffffu);
  }
};

}  // namespace

namespace {

std::vector<std::uint32_t> propagate(const Positions& refined, const Adjacency& ra,
                                     const Positions& suspect, const Adjacency& sa,
                                     const VertexMatch& seeds, const PointIndex& suspect_index) {
  const auto K = static_cast<std::size_t>(refined.rows());
  const auto V = static_cast<std::size_t>(suspect.rows());
  std::vector<std::uint32_t> r2s(K, kNoMatch), s2r(V, kNoMatch);
  std::vector<std::uint32_t> queue;
  for (std::size_t k = 0; k < K; ++k) {
    if (!seeds.used[k]) continue;
    const auto s =
        suspect_index.nearest(seeds.targets.row(static_cast<Eigen::Index>(k)).transpose()).index;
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
      if (best == kNoMatch || s2r[best] != kNoMatch || !(d1 < 0.25 * d2) ||
          !(d1 < 0.0625 * step.squaredNorm()))
        continue;
      r2s[r2] = best;
      s2r[best] = r2;
      queue.push_back(r2);
    }
  }
  return r2s;
}

}  // namespace

std::vector<std::uint32_t> propagate_matches(
    const Positions& refined, const std::vector<std::array<std::uint32_t, 3>>& refined_triangles,
    const Positions& suspect, const std::vector<std::array<std::uint32_t, 3>>& suspect_triangles,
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
void refit_matched(const SparseRows& rows, const Adjacency& ra, const Adjacency& sa,
                   const Positions& suspect, const PointIndex& suspect_index, CageSolver& solver,
                   double max_rms_ratio, VertexFit& f) {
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
    std::nth_element(sorted.begin(),
                     sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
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
void trim_matched(const SparseRows& rows, const PointIndex& suspect_index, CageSolver& solver,
                  double max_rms_ratio, VertexFit& f) {
  const auto K = static_cast<std::size_t>(rows.rows());
  SampleTargets t;
  t.forms.assign(K, Eigen::Matrix3d::Zero());
  Positions cage = f.cage;
  for (int round = 0; round < 4; ++round) {
    const Positions X = rows * cage;
    const VertexMatch m = mutual_nearest(X, suspect_index);
    std::vector<double> d;
    for (std::size_t k = 0; k < K; ++k)
      if (m.used[k])
        d.push_back(
            (X.row(static_cast<Eigen::Index>(k)) - m.targets.row(static_cast<Eigen::Index>(k)))
                .norm());
    if (d.empty()) return;
    std::vector<double> sorted = d;
    std::nth_element(sorted.begin(),
                     sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double tau = std::max(3.0 * sorted[sorted.size() / 2], 1e-9 * f.spacing);
    t.points = X;
    std::size_t kept = 0;
    for (std::size_t k = 0, j = 0; k < K; ++k) {
      const bool keep = m.used[k] && d[j] <= tau;
      if (m.used[k]) ++j;
      if (keep)
        t.points.row(static_cast<Eigen::Index>(k)) = m.targets.row(static_cast<Eigen::Index>(k));
      t.forms[k] = keep ? Eigen::Matrix3d(Eigen::Matrix3d::Identity())
                        : Eigen::Matrix3d(Eigen::Matrix3d::Zero());
      kept += keep;
    }
    cage = solver.solve(t, cage, 1e-6);
    ++f.rounds;
    const Positions Y = rows * cage;
    double sum2 = 0;
    for (std::size_t k = 0; k < K; ++k)
      if (t.forms[k](0, 0) > 0)
        sum2 += (Y.row(static_cast<Eigen::Index>(k)) - t.points.row(static_cast<Eigen::Index>(k)))
                    .squaredNorm();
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
void refit_both(const SparseRows& rows, const Adjacency& ra, const Adjacency& sa,
                const Positions& suspect, const PointIndex& suspect_index, CageSolver& solver,
                double max_rms_ratio, VertexFit& f) {
  refit_matched(rows, ra, sa, suspect, suspect_index, solver, max_rms_ratio, f);
  if (!f.accepted) trim_matched(rows, suspect_index, solver, max_rms_ratio, f);
}

}  // namespace

VertexFit fit_to_vertices(const SparseRows& rows,
                          const std::vector<std::array<std::uint32_t, 3>>& refined_triangles,
                          const Positions& start, const Positions& suspect,
                          const std::vector<std::array<std::uint32_t, 3>>& suspect_triangles,
                          const PointIndex& suspect_index, int max_rounds, double min_fraction,
                          double max_rms_ratio, bool refit) {
  constexpr double kRatio = 0.5;
  VertexFit f;
  f.cage = start;
  const auto K = static_cast<std::size_t>(rows.rows());
  const Adjacency ra(K, refined_triangles),
      sa(static_cast<std::size_t>(suspect.rows()), suspect_triangles);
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
      t.forms[k] = m ? Eigen::Matrix3d(Eigen::Matrix3d::Identity())
                     : Eigen::Matrix3d(Eigen::Matrix3d::Zero());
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

void refit_vertices(const SparseRows& rows,
                    const std::vector<std::array<std::uint32_t, 3>>& refined_triangles,
                    const Positions& suspect,
                    const std::vector<std::array<std::uint32_t, 3>>& suspect_triangles,
                    const PointIndex& suspect_index, double min_fraction, double max_rms_ratio,
                    VertexFit& f) {
  if (f.accepted || f.rounds == 0 || f.fraction < min_fraction) return;
  const auto K = static_cast<std::size_t>(rows.rows());
  const Adjacency ra(K, refined_triangles),
      sa(static_cast<std::size_t>(suspect.rows()), suspect_triangles);
  CageSolver solver(rows);
  refit_both(rows, ra, sa, suspect, suspect_index, solver, max_rms_ratio, f);
}

VertexFit fit_in_order(const SparseRows& rows, const Positions& start, const Positions& suspect,
                       double max_rms, double prior) {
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
  // keeps it out of the cage's high frequencies, which subdivision damps and a plain solve
  // amplifies.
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
