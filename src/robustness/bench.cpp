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
      {"lff+conv+spread+affine", Modulation::LFF, CodeKind::Convolutional, true, false, Align::Affine},
  };
  return v;
}

std::vector<BenchAttack> default_attacks() {
  std::vector<BenchAttack> v;
  for (const AttackSpec* s : bench_attacks()) v.push_back({s->name, s->bench_strengths});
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

std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  std::uint64_t s = a * 0x9e3779b97f4a7c15ULL ^ (b + 0x632be59bd9b4e019ULL);
  return splitmix64(s);
}

std::uint64_t hash_string(const std::string& s) {
  Digest d = sha256(s);
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(d[static_cast<std::size_t>(i)]) << (8 * i);
  return v;
}

Positions attacked_positions(const BenchAttack& a, double strength, const Positions& p, DetRng& rng) {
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
};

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
    CageDocument doc = read_cage(path);
    Cage cage = doc.cage;
    resolve_default_scheme(cage);
    const std::size_t n = cage.num_vertices();
    const std::size_t null_dim = connected_components(cage.topology);
    const std::size_t available = n - null_dim;
    SpectralOptions so;
    so.solver = SpectralOptions::Solver::Dense;
    CageAnalysis analysis;
    analysis.normalisation = normalisation_of(cage.positions);
    analysis.basis = compute_basis(cage.topology, available, so);
    analysis.coefficients = coefficients(analysis.basis, normalise(cage.positions, analysis.normalisation));

    // One plan per variant; the rate is the same for all (auto: the paper's choice for this cage).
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
      Prepared p;
      // The coefficient count follows embed's rule for this cage size (every coefficient of a
      // dense basis, two code words on the partial one), so the bench measures what the CLI
      // does; the basis itself is computed dense here, which gives the same columns (to 1e-9).
      p.plan = resolve_code(wo, n, null_dim, available, n <= SpectralOptions{}.dense_max_vertices);
      p.plan.salt = cage_salt(cage);
      plan_strengths(p.plan, analysis.coefficients, n, 0);
      p.analysis = analysis;
      prepared.push_back(std::move(p));
    }

    // Distortion of each variant (limit surface, level 3), mean over 3 random messages.
    for (std::size_t vi = 0; vi < cfg.variants.size(); ++vi) {
      DistortionRow d;
      d.cage = cage.name;
      d.variant = cfg.variants[vi].name;
      d.coefficients = prepared[vi].plan.used();
      for (int t = 0; t < 3; ++t) {
        DetRng rng(mix(cfg.seed, mix(hash_string(cage.name), 1000 + static_cast<std::uint64_t>(t))));
        Bits msg(cfg.bits);
        for (auto& b : msg) b = static_cast<std::uint8_t>(rng.next_u64() & 1);
        Bytes key = rng.bytes(32);
        Positions marked = embed_positions(cage, prepared[vi], msg, key);
        Distortion dist = surface_distortion(cage, marked, 3);
        d.l1 += dist.l1 / 3;
        d.l2 += dist.l2 / 3;
        d.linf += dist.linf / 3;
      }
      result.distortion.push_back(d);
    }

    for (const BenchAttack& attack : cfg.attacks) {
      for (std::size_t si = 0; si < attack.strengths.size(); ++si) {
        const double strength = attack.strengths[si];
        std::vector<std::vector<Trial>> trials(cfg.variants.size(), std::vector<Trial>(cfg.trials));
        tbb::parallel_for(std::size_t(0), cfg.trials, [&](std::size_t t) {
          // Paired design: every variant sees the same message, key and attack randomness.
          const std::uint64_t base =
              mix(mix(cfg.seed, hash_string(cage.name + "/" + attack.name)), mix(si, t));
          for (std::size_t vi = 0; vi < cfg.variants.size(); ++vi) {
            DetRng rng(base);
            Bits msg(cfg.bits);
            for (auto& b : msg) b = static_cast<std::uint8_t>(rng.next_u64() & 1);
            Bytes key = rng.bytes(32);
            Positions marked = embed_positions(cage, prepared[vi], msg, key);
            Positions attacked = attacked_positions(attack, strength, marked, rng);
            Positions aligned = fit(attacked, cage.positions, cfg.variants[vi].align);
            Extraction e = extract(prepared[vi].plan, analysis, aligned, key, msg);
            trials[vi][t] = {e.correlation, e.bit_error_rate, e.false_alarm_probability < 1e-6};
          }
        });
        for (std::size_t vi = 0; vi < cfg.variants.size(); ++vi) {
          BenchRow row;
          row.cage = cage.name;
          row.attack = attack.name;
          row.variant = cfg.variants[vi].name;
          row.strength = strength;
          row.trials = cfg.trials;
          row.vertices = n;
          row.coefficients = prepared[vi].plan.used();
          row.min_correlation = 100;
          for (const Trial& tr : trials[vi]) {
            row.mean_correlation += tr.correlation / static_cast<double>(cfg.trials);
            row.mean_ber += tr.ber / static_cast<double>(cfg.trials);
            row.detected_fraction += (tr.detected ? 1.0 : 0.0) / static_cast<double>(cfg.trials);
            row.min_correlation = std::min(row.min_correlation, tr.correlation);
          }
          result.rows.push_back(row);
        }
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
       "mean_ber,detected_fraction\n";
  for (const BenchRow& row : r.rows)
    s << row.cage << "," << row.vertices << "," << row.attack << "," << row.strength << ","
      << row.variant << "," << row.coefficients << "," << row.trials << "," << row.mean_correlation
      << "," << row.min_correlation << "," << row.mean_ber << "," << row.detected_fraction << "\n";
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
