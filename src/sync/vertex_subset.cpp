#include "sync/vertex_subset.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "registration/point_index.h"
#include "sync/cage_solver.h"
#include "sync/vertex_match.h"

namespace cagemark {

SubsetFit fit_vertex_subset(const SparseRows& rows, const Positions& start,
                            const Positions& suspect, double min_fraction, double min_redundancy,
                            double max_rms_ratio) {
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
      const double d2 = nb.size() > 1 ? std::sqrt(nb[1].squared_distance)
                                      : std::numeric_limits<double>::infinity();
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
    std::nth_element(sorted.begin(),
                     sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    f.median = sorted[sorted.size() / 2];
    f.exact = static_cast<std::size_t>((e.array() <= kExact * f.spacing).count());
    ++f.rounds;
  }
  f.fraction = static_cast<double>(f.pairs) / static_cast<double>(V);
  f.exact_evidence = static_cast<double>(f.exact) > kEvidence * n;
  f.accepted =
      f.rounds > kAnneal && static_cast<double>(f.pairs) > min_redundancy * n &&
      ((f.fraction >= min_fraction && f.median <= max_rms_ratio * f.spacing) || f.exact_evidence);
  return f;
}

SubsetChoice choose_vertex_subset(
    const std::vector<std::pair<std::string, const SparseRows*>>& candidates,
    const Positions& fitted, const std::vector<std::pair<std::size_t, Positions>>& other_trials,
    const Positions& suspect, const std::function<double(const Positions&)>& judge, double close,
    double judge_floor, double judge_margin, std::map<std::string, double>& attempts) {
  double closest = 0;  // the largest share paired from `fitted`
  auto best_from = [&](const Positions& from, bool record) {
    SubsetChoice best;
    for (const auto& [name, rows] : candidates) {
      SubsetFit sf = fit_vertex_subset(*rows, from, suspect);
      if (record && sf.spacing > 0) {
        attempts[name + " (subset)"] = sf.fraction;
        closest = std::max(closest, sf.fraction);
      }
      const SubsetFit& b = best.fit;
      const bool better = !b.accepted || (sf.exact_evidence && !b.exact_evidence) ||
                          (sf.exact_evidence && b.exact_evidence && sf.exact > b.exact) ||
                          (!sf.exact_evidence && !b.exact_evidence &&
                           sf.median / sf.spacing < b.median / b.spacing);
      if (sf.accepted && better) {
        best.fit = std::move(sf);
        best.name = name;
      }
    }
    return best;
  };
  SubsetChoice chosen = best_from(fitted, true);
  if (chosen.fit.accepted || closest < close || !judge || other_trials.empty()) return chosen;
  const double surface_judgement = judge(fitted);
  if (!(surface_judgement < judge_floor)) return chosen;
  double best_judgement = surface_judgement + judge_margin;
  for (const auto& [p, trial_cage] : other_trials) {
    SubsetChoice g = best_from(trial_cage, false);
    if (!g.fit.accepted) continue;
    const double j = judge(g.fit.cage);
    if (j > best_judgement) {
      best_judgement = j;
      chosen = std::move(g);
      chosen.pose = static_cast<int>(p);
      chosen.surface_judgement = surface_judgement;
      chosen.subset_judgement = j;
    }
  }
  return chosen;
}

}  // namespace cagemark
