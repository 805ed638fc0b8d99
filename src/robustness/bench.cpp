#include "robustness/bench.h"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "attacks/attacks.h"
#include "attacks/registry.h"
#include "core/error.h"
#include "formats/cage_io.h"
#include "metrics/distortion.h"
#include "registration/transform.h"
#include "watermark/detection.h"
#include "watermark/invariant_layout.h"
#include "watermark/mark.h"
#include "watermark/plan.h"

namespace cagemark {

std::vector<BenchVariant> default_variants() {
  // Paper variants: equal coefficient count (the code length of the rate), no spreading, no
  // global fit, Eq. 19 averaging — Figs. 11–13 exactly.
  std::vector<BenchVariant> v = {
      {"simple+repetition", Modulation::Simple, CodeKind::Repetition, false, true, Align::None},
      {"simple+conv", Modulation::Simple, CodeKind::Convolutional, false, true, Align::None},
      {"lff+repetition", Modulation::LFF, CodeKind::Repetition, false, true, Align::None},
      {"lff+conv", Modulation::LFF, CodeKind::Convolutional, false, true, Align::None},
      // Extensions, one at a time and together (the cagemark default is the last).
      {"lff+conv+affine", Modulation::LFF, CodeKind::Convolutional, false, true, Align::Affine},
      {"lff+conv+spread", Modulation::LFF, CodeKind::Convolutional, true, false, Align::None},
      {"lff+conv+spread+affine", Modulation::LFF, CodeKind::Convolutional, true, false,
       Align::Affine},
      // Symmetry-aware: the mark on the cage's group-invariant carriers, for any group
      // (invariant) or for groups with an axis of 3 or more turns or over 4 elements (auto).
      {"invariant+affine", Modulation::LFF, CodeKind::Convolutional, true, false, Align::Affine,
       LayoutChoice::Invariant},
      {"auto+affine", Modulation::LFF, CodeKind::Convolutional, true, false, Align::Affine,
       LayoutChoice::Auto},
  };
  return v;
}

std::vector<BenchAttack> default_attacks() {
  std::vector<BenchAttack> v;
  for (const AttackSpec* s : bench_attacks()) v.push_back({s->name, s->bench_strengths});
  // Noise of amplitude E, then the average over the group: what remains of the noise is in the
  // invariant band (E = 0: the plain average). Not a registry attack: it needs the group.
  v.push_back({"symmetrise", {0, 0.001, 0.002, 0.003}});
  return v;
}

std::vector<BenchAttack> bench_attacks_named(const std::vector<std::string>& names) {
  std::vector<BenchAttack> keep;
  for (const BenchAttack& at : default_attacks())
    if (std::find(names.begin(), names.end(), at.name) != names.end()) keep.push_back(at);
  if (keep.size() != names.size()) {
    std::string all;
    for (const BenchAttack& at : default_attacks()) all += (all.empty() ? "" : ",") + at.name;
    throw UsageError("--attacks takes a comma-separated subset of " + all);
  }
  return keep;
}

namespace {

Positions attacked_positions(const BenchAttack& a, double strength, const SymmetryGroup& group,
                             const Positions& p, DetRng& rng) {
  if (a.name == "symmetrise")
    return symmetrise(strength > 0 ? noise_symmetric(p, strength, rng) : p, group);
  const AttackSpec* spec = find_attack(a.name);
  if (!spec || spec->bench_strengths.empty())
    throw UsageError("unknown bench attack '" + a.name + "'");
  return attack_positions(spec->kind, strength, p, rng);
}

Positions fit(const Positions& suspect, const Positions& reference, Align align) {
  if (align == Align::Affine) return fit_affine(suspect, reference).apply(suspect);
  if (align == Align::Similarity) return fit_similarity(suspect, reference).apply(suspect);
  return suspect;
}

struct Trial {
  double correlation = 0, ber = 0;
  bool detected = false;
  std::size_t bits = 0;
  double attack_rms = 0, mark_rms = 0;
};

/// Coefficients per axis (spectral) or invariant carriers that carry the code word.
std::size_t slots(const Plan& p) { return p.layout == Layout::Invariant ? p.carriers : p.used(); }

double rms_from(const Positions& a, const Positions& original, double side) {
  return std::sqrt((a - original).rowwise().squaredNorm().mean()) / side;
}

/// One bench cage, analysed once for every variant: its size, frame, symmetry group and dense
/// spectral analysis.
struct BenchCage {
  Cage cage;
  std::size_t n = 0, null_dim = 0, available = 0;  ///< vertices, components, usable columns
  SpectralOptions so;
  double side = 0;  ///< largest bounding-box side (the RMS unit)
  SymmetryGroup group;
  CageAnalysis analysis;
};

BenchCage load_bench_cage(const std::string& path) {
  BenchCage b;
  CageDocument doc = read_cage(path);
  b.cage = doc.cage;
  resolve_default_scheme(b.cage);
  const Cage& cage = b.cage;
  b.n = cage.num_vertices();
  b.null_dim = connected_components(cage.topology);
  b.available = b.n - b.null_dim;
  b.so.solver = SpectralOptions::Solver::Dense;
  b.side = bounding_box(cage.positions).largest_side();
  // The symmetrisation attacker's group: the whole group of the unmarked cage, the strongest
  // one (a group found on a marked copy is a subgroup of it, or smaller still).
  SymmetryOptions sym;
  sym.tolerance = kBenchSymmetryTolerance;
  b.group = find_symmetry_group(cage.topology, cage.positions, sym);
  b.analysis.normalisation = normalisation_of(cage.positions);
  b.analysis.basis = compute_basis(cage.topology, b.available, b.so);
  b.analysis.coefficients =
      coefficients(b.analysis.basis, normalise(cage.positions, b.analysis.normalisation));
  return b;
}

/// One plan per variant; the rate is the same for all (auto: the paper's choice for this cage).
std::vector<Prepared> prepare_variants(const BenchConfig& cfg, const BenchCage& b) {
  std::vector<Prepared> prepared;
  for (const BenchVariant& v : cfg.variants) {
    WatermarkOptions wo;
    wo.bits = cfg.bits;
    wo.alpha = cfg.alpha;
    wo.modulation = v.modulation;
    wo.code = v.code;
    wo.rate_inverse = cfg.rate_inverse;
    wo.spread = v.spread;
    wo.scramble = true;
    wo.weighted_combining = !v.paper_combining;
    wo.layout = v.layout;
    Prepared p;
    // The coefficient count follows embed's rule for this cage size (every coefficient of a
    // dense basis, two code words on the partial one), so the bench measures what the CLI
    // does; the basis itself is computed dense here, which gives the same columns (to 1e-9).
    p.plan =
        resolve_code(wo, b.n, b.null_dim, b.available, b.n <= SpectralOptions{}.dense_max_vertices);
    p.plan.salt = cage_salt(b.cage);
    plan_strengths(p.plan, b.analysis.coefficients, b.n, 0);
    p.analysis = b.analysis;
    plan_invariant(b.cage, wo, b.so, p);
    prepared.push_back(std::move(p));
  }
  return prepared;
}

/// Distortion of each variant (limit surface, level 3), mean over 3 random messages.
void measure_distortion(const BenchConfig& cfg, const BenchCage& b,
                        const std::vector<Prepared>& prepared, BenchResult& result) {
  for (std::size_t vi = 0; vi < cfg.variants.size(); ++vi) {
    DistortionRow d;
    d.cage = b.cage.name;
    d.variant = cfg.variants[vi].name;
    d.coefficients = slots(prepared[vi].plan);
    for (int t = 0; t < 3; ++t) {
      DetRng rng(mix_seeds(
          cfg.seed, mix_seeds(string_seed(b.cage.name), 1000 + static_cast<std::uint64_t>(t))));
      Bits msg(cfg.bits);
      for (auto& bit : msg) bit = static_cast<std::uint8_t>(rng.next_u64() & 1);
      Bytes key = rng.bytes(32);
      Positions marked = embed_positions(b.cage, prepared[vi], msg, key);
      Distortion dist = surface_distortion(b.cage, marked, 3);
      d.l1 += dist.l1 / 3;
      d.l2 += dist.l2 / 3;
      d.linf += dist.linf / 3;
    }
    result.distortion.push_back(d);
  }
}

/// cfg.trials trials of every variant against one attack strength (trials[variant][trial]).
std::vector<std::vector<Trial>> run_trials(const BenchConfig& cfg, const BenchCage& b,
                                           const std::vector<Prepared>& prepared,
                                           const BenchAttack& attack, std::size_t si) {
  const double strength = attack.strengths[si];
  const Cage& cage = b.cage;
  std::vector<std::vector<Trial>> trials(cfg.variants.size(), std::vector<Trial>(cfg.trials));
  tbb::parallel_for(std::size_t(0), cfg.trials, [&](std::size_t t) {
    // Paired design: every variant sees the same message, key and attack randomness.
    const std::uint64_t base = mix_seeds(
        mix_seeds(cfg.seed, string_seed(cage.name + "/" + attack.name)), mix_seeds(si, t));
    for (std::size_t vi = 0; vi < cfg.variants.size(); ++vi) {
      DetRng rng(base);
      Bits msg(cfg.bits);
      for (auto& bit : msg) bit = static_cast<std::uint8_t>(rng.next_u64() & 1);
      Bytes key = rng.bytes(32);
      Positions marked = embed_positions(cage, prepared[vi], msg, key);
      Positions attacked = attacked_positions(attack, strength, b.group, marked, rng);
      Positions aligned = fit(attacked, cage.positions, cfg.variants[vi].align);
      Extraction e = extract(prepared[vi].plan, prepared[vi].analysis, aligned, key, msg);
      trials[vi][t] = {e.correlation,
                       e.bit_error_rate,
                       e.false_alarm_probability < 1e-6,
                       e.bits_matched,
                       rms_from(attacked, cage.positions, b.side),
                       rms_from(marked, cage.positions, b.side)};
    }
  });
  return trials;
}

/// The table row of one variant's trials.
BenchRow summarise(const BenchConfig& cfg, const BenchCage& b, const Prepared& prepared,
                   const BenchVariant& variant, const BenchAttack& attack, double strength,
                   const std::vector<Trial>& trials) {
  BenchRow row;
  row.cage = b.cage.name;
  row.attack = attack.name;
  row.variant = variant.name;
  row.strength = strength;
  row.trials = cfg.trials;
  row.vertices = b.n;
  row.coefficients = slots(prepared.plan);
  row.min_correlation = 100;
  row.min_bits = static_cast<double>(cfg.bits);
  for (const Trial& tr : trials) {
    const double w = 1.0 / static_cast<double>(cfg.trials);
    row.mean_bits += w * static_cast<double>(tr.bits);
    row.min_bits = std::min(row.min_bits, static_cast<double>(tr.bits));
    row.attack_rms += w * tr.attack_rms;
    row.mark_rms += w * tr.mark_rms;
    row.mean_correlation += tr.correlation / static_cast<double>(cfg.trials);
    row.mean_ber += tr.ber / static_cast<double>(cfg.trials);
    row.detected_fraction += (tr.detected ? 1.0 : 0.0) / static_cast<double>(cfg.trials);
    row.min_correlation = std::min(row.min_correlation, tr.correlation);
  }
  return row;
}

}  // namespace

BenchResult run_bench(const BenchConfig& cfg,
                      const std::function<void(std::size_t, std::size_t)>& progress) {
  if (cfg.cage_paths.empty()) throw UsageError("bench needs at least one cage");
  if (cfg.trials == 0) throw UsageError("--trials must be at least 1");
  std::unique_ptr<tbb::global_control> limit;
  if (cfg.jobs > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  static_cast<std::size_t>(cfg.jobs));
  BenchResult result;
  std::size_t total = 0, done = 0;
  for (const auto& a : cfg.attacks) total += a.strengths.size();
  total *= cfg.cage_paths.size();

  for (const std::string& path : cfg.cage_paths) {
    const BenchCage b = load_bench_cage(path);
    const std::vector<Prepared> prepared = prepare_variants(cfg, b);
    measure_distortion(cfg, b, prepared, result);
    for (const BenchAttack& attack : cfg.attacks) {
      for (std::size_t si = 0; si < attack.strengths.size(); ++si) {
        const std::vector<std::vector<Trial>> trials = run_trials(cfg, b, prepared, attack, si);
        for (std::size_t vi = 0; vi < cfg.variants.size(); ++vi)
          result.rows.push_back(summarise(cfg, b, prepared[vi], cfg.variants[vi], attack,
                                          attack.strengths[si], trials[vi]));
        if (progress) progress(++done, total);
      }
    }
  }
  return result;
}

std::string bench_csv(const BenchResult& r) {
  std::ostringstream s;
  s.precision(6);
  s << "cage,vertices,attack,strength,variant,coefficients,trials,mean_correlation,min_correlation,"
       "mean_ber,detected_fraction,mean_bits,min_bits,attack_rms,mark_rms\n";
  for (const BenchRow& row : r.rows)
    s << row.cage << "," << row.vertices << "," << row.attack << "," << row.strength << ","
      << row.variant << "," << row.coefficients << "," << row.trials << "," << row.mean_correlation
      << "," << row.min_correlation << "," << row.mean_ber << "," << row.detected_fraction << ","
      << row.mean_bits << "," << row.min_bits << "," << row.attack_rms << "," << row.mark_rms
      << "\n";
  return s.str();
}

std::string distortion_csv(const BenchResult& r) {
  std::ostringstream s;
  s.precision(6);
  s << "cage,variant,coefficients,l1,l2,linf\n";
  for (const DistortionRow& d : r.distortion)
    s << d.cage << "," << d.variant << "," << d.coefficients << "," << d.l1 << "," << d.l2 << ","
      << d.linf << "\n";
  return s.str();
}

}  // namespace cagemark
