#include "watermark/invariant_layout.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include "core/error.h"
#include "ecc/convolutional.h"
#include "watermark/plan.h"

namespace cagemark {

namespace {

/// Auto: the invariant layout for a group with an N-fold axis, N >= 3 (surfaces of revolution,
/// N-fold parts), or of more than 4 elements. Averaging over a smaller group (a mirror, a
/// half-turn and its mirrors) leaves a spectral mark 1/2 to 1/4 of its energy: the bishop and the
/// vase read it after symmetrisation (100 %), the 72-vertex helmet (2-fold axis, order 4) mostly
/// (90 %), while its two half-energy marks lost bits through synchronisation (OpenMesh's
/// decimation to 3x: 29/32 against 32/32) — results/symmetry, docs/threat-model.md.
constexpr std::size_t kAutoMinFold = 3;
constexpr std::size_t kAutoMinOrder = 5;

/// The strongest code the carriers hold: what resolve_code picks with `available` = carriers
/// (rate 1/3, else 1/2, or the user's rate/code), else — unless the user asked for a rate — the
/// message bits themselves repeated over the carriers (code length k). nullopt when even k
/// carriers are not there.
std::optional<Plan> invariant_code(const WatermarkOptions& o, const Plan& spectral, std::size_t n,
                                   std::size_t carriers) {
  try {
    Plan p = resolve_code(o, n, spectral.first_column, carriers, true);
    return p;
  } catch (const CapacityError&) {
  }
  if (o.rate_inverse != 0 || !o.generators.empty() || carriers < o.bits) return std::nullopt;
  WatermarkOptions r = o;
  r.code = CodeKind::Repetition;
  r.rate_inverse = 2;
  Plan p = resolve_code(r, n, spectral.first_column,
                        std::max(carriers, coded_length(default_code(2), o.bits)), true);
  p.code_length = o.bits;  // uncoded: each copy is the (scrambled) message itself
  return p;
}

std::string summary_text(const SymmetryGroup& g) { return summarise(g).text; }

}  // namespace

void plan_invariant(const Cage& cage, const WatermarkOptions& o, const SpectralOptions& spectral,
                    Prepared& prepared) {
  if (o.layout == LayoutChoice::Spectral) return;
  if (!(o.symmetry_tolerance >= 0) || !std::isfinite(o.symmetry_tolerance))
    throw UsageError("--symmetry-tolerance must be a finite number >= 0");
  Plan& plan = prepared.plan;
  CageAnalysis& a = prepared.analysis;
  SymmetryOptions so;
  so.tolerance = o.symmetry_tolerance * o.alpha;
  a.group = find_symmetry_group(cage.topology, cage.positions, so);
  if (a.group.trivial()) {
    plan.layout_note =
        "no symmetry within " + std::to_string(so.tolerance) + " of the bbox side: spectral layout";
    return;
  }
  if (o.layout == LayoutChoice::Auto && summarise(a.group).fold < kAutoMinFold &&
      a.group.order() < kAutoMinOrder) {
    plan.layout_note = "symmetry group " + summary_text(a.group) +
                       ": averaging over it leaves the spectral mark 1/" +
                       std::to_string(a.group.order()) + " of its energy, spectral layout";
    return;
  }
  const std::size_t n = cage.num_vertices();
  double energy = 0;  // of the spectral plan, normalised units²
  for (double b : plan.beta) energy += 3.0 * (plan.alpha * b) * (plan.alpha * b);
  // About two rate-1/3 code words of carriers, the lowest in frequency.
  const std::size_t want = 2 * coded_length(default_code(3), o.bits);
  a.carriers = invariant_carriers(cage.topology, cage.positions, a.group, want,
                                  spectral.cluster_tolerance, false);
  a.original = normalise(cage.positions, a.normalisation);
  const std::size_t r = a.carriers.size();
  if (a.carriers.invariant_dimension > kMaxInvariantDimension) {
    const std::string why = "the cage's symmetry group (" + summary_text(a.group) + ") leaves " +
                            std::to_string(a.carriers.invariant_dimension) +
                            " invariant dimensions, more than the " +
                            std::to_string(kMaxInvariantDimension) + " solved for";
    if (o.layout == LayoutChoice::Invariant) throw CapacityError(why + " (use --layout spectral)");
    plan.layout_note = why + ": spectral layout (averaging over the group can remove it)";
    a.carriers = {};
    return;
  }
  const std::optional<Plan> code = invariant_code(o, plan, n, r);
  if (!code) {
    const std::string why =
        "the cage's symmetry group (" + summary_text(a.group) + ") leaves " + std::to_string(r) +
        " invariant carriers; a " + std::to_string(o.bits) + "-bit mark needs at least " +
        std::to_string(o.rate_inverse ? coded_length(default_code(o.rate_inverse), o.bits)
                                      : o.bits);
    if (o.layout == LayoutChoice::Invariant)
      throw CapacityError(
          why +
          " (use fewer --bits, or --layout spectral, which averaging over the group can remove)");
    plan.layout_note = why + ": spectral layout (averaging over the group can remove it)";
    a.carriers = {};
    return;
  }
  if (!(o.carrier_share > 0 && o.carrier_share <= 1))
    throw UsageError("the carriers' share of the mark's energy must be in (0, 1]");
  plan.carrier_code = code->code;
  plan.carrier_conv = code->conv;
  plan.carrier_code_length = code->code_length;
  plan.carrier_share = o.carrier_share;
  plan.layout = Layout::Invariant;
  plan.symmetry_order = a.group.order();
  plan.symmetry_digest = group_digest(a.group);
  plan.symmetry_tolerance = so.tolerance;
  plan.carriers = r;
  plan.carrier_amplitude = std::sqrt(o.carrier_share * energy / static_cast<double>(r));
  const Plan cp = carrier_part(plan);
  plan.layout_note =
      "invariant: " + summary_text(a.group) + "; " + std::to_string(r) + " carriers (of " +
      std::to_string(a.carriers.invariant_dimension) + " invariant dimensions), " +
      (cp.code == CodeKind::Convolutional ? "rate 1/" + std::to_string(cp.rate_inverse())
                                          : std::string("uncoded")) +
      ", " + std::to_string(cp.copies()) + " cop" + (cp.copies() == 1 ? "y" : "ies") + ", " +
      std::to_string(static_cast<int>(std::lround(100 * o.carrier_share))) +
      " % of the energy; the rest spectral, orthogonal to the invariant fields";
}

void analyse_invariant(const Cage& original, const Plan& plan, CageAnalysis& a,
                       const SpectralOptions& spectral) {
  SymmetryOptions so;
  so.tolerance = plan.symmetry_tolerance;
  a.group = find_symmetry_group(original.topology, original.positions, so);
  if (a.group.order() != plan.symmetry_order || group_digest(a.group) != plan.symmetry_digest)
    throw RecordError(
        "this cagemark finds another symmetry group for the recorded cage (" +
        summary_text(a.group) + ") than the one that embedded the mark (order " +
        std::to_string(plan.symmetry_order) +
        "); verifying would give a wrong verdict — use the cagemark version that wrote the record");
  a.carriers = invariant_carriers(original.topology, original.positions, a.group, plan.carriers,
                                  spectral.cluster_tolerance, true);
  a.original = normalise(original.positions, a.normalisation);
  if (a.carriers.size() != plan.carriers)
    throw RecordError("the recorded cage has " + std::to_string(a.carriers.size()) +
                      " invariant carriers here but the record says " +
                      std::to_string(plan.carriers));
}

Positions invariant_delta(const Plan& plan, const InvariantCarriers& carriers, const Bits& codeword,
                          const KeyedTables& t) {
  const std::size_t m = plan.code_length, copies = plan.copies();
  std::vector<double> amplitude(carriers.size());
  for (std::size_t j = 0; j < amplitude.size(); ++j) {
    const std::size_t bit = t.perm(0, j / m, copies).perm[j % m];
    amplitude[j] = (codeword[bit] ? 1.0 : -1.0) * plan.carrier_amplitude;
  }
  return carrier_delta(carriers, amplitude);
}

std::vector<double> invariant_soft(const Plan& plan, const InvariantCarriers& carriers,
                                   const Positions& diff, const KeyedTables& t) {
  const std::size_t m = plan.code_length, copies = plan.copies();
  const std::vector<double> proj = carrier_projections(carriers, diff);
  std::vector<double> num(m, 0.0), den(m, 0.0);
  const double a = plan.carrier_amplitude > 0 ? plan.carrier_amplitude : 1.0;
  for (std::size_t j = 0; j < proj.size(); ++j) {
    const std::size_t bit = t.perm(0, j / m, copies).perm[j % m];
    num[bit] += proj[j] / a;
    den[bit] += 1.0;
  }
  std::vector<double> soft(m);
  for (std::size_t i = 0; i < m; ++i) soft[i] = den[i] > 0 ? num[i] / den[i] : 0.0;
  return soft;
}

}  // namespace cagemark
