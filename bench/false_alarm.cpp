// Empirical false-alarm rate of verification: verify many cages that carry no mark of
// the record's key against records, count how often `detected` comes out, and compare the
// distribution of matched bits with the binomial model of watermark/detection.h (under no mark
// of this key the k decoded bits are fair coin flips, matched ~ Binomial(k, 1/2)).
//
// Scenarios, each on every cage given (default: samples/vase.obj, samples/blob.obj and a
// generated torus), every trial with a fresh random key and message for the record:
//  - unmarked:   the original cage plus symmetric noise of 0.2 % of the bounding box (an unmarked
//                copy that went through a pipeline; noise keeps it from being bit-identical);
//  - other_key:  the cage marked with another random key and message (another owner's mark,
//                or an attacker's re-marking), at the default strength;
//  - exact_copy: the original itself (no signal at all; must never be detected);
//  - tessellated: the unmarked cage subdivided once with its own scheme (OpenSubdiv) plus 0.1 %
//                noise — a dense suspect that goes through synchronisation (sync/); each
//                synchronised suspect is checked against --keys-per-suspect records, since the
//                fit does not depend on the key.
// Verification is verify_cage as `cagemark verify` runs it (correspondence, affine fit,
// Bonferroni correction over candidate maps, threshold 1e-6); for tessellations the same steps
// with one synchronisation per suspect.
//
// Writes <out>/summary.csv, <out>/matched_bits.csv (observed vs binomial counts) and
// <out>/calibration.csv (observed P[FAP < t] vs t). Deterministic for a seed and trial count,
// whatever --jobs. Usage: false_alarm [--trials N] [--tess-trials N] [--keys-per-suspect K]
// [--seed S] [--jobs J] [--out DIR] [cage...]   (trials per scenario, over all cages)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "core/error.h"
#include "core/prf.h"
#include "formats/cage_io.h"
#include "pipeline/verify.h"
#include "watermark/detection.h"
#include "watermark/mark.h"

namespace fs = std::filesystem;
using namespace cagemark;

namespace {

struct Trial {
  std::size_t matched = 0;
  double fap = 1;
  bool detected = false;
  bool corresponded = true;  ///< false: no correspondence (nothing extracted, never detected)
};

struct Scenario {
  const char* name;
  const char* suspect;
};
const Scenario kScenarios[] = {
    {"unmarked", "original + 0.2% symmetric noise"},
    {"other_key", "marked with another key and message"},
    {"exact_copy", "original, bit-identical"},
    {"tessellated", "original subdivided once + 0.1% noise, synchronised"},
};
constexpr int kScenarios_n = 4;

constexpr double kTwoPi = 6.283185307179586;

/// A closed n x m quad torus with a bump, so that it has no rotational symmetry.
Cage torus(int n, int m) {
  Cage c;
  c.name = "torus";
  c.topology.num_vertices = static_cast<std::size_t>(n * m);
  c.positions.resize(n * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double a = kTwoPi * i / n, b = kTwoPi * j / m;
      const double r = 0.5 + 0.1 * std::exp(-4 * (a - 1) * (a - 1));
      c.positions.row(i * m + j) << (1 + r * std::cos(b)) * std::cos(a),
          (1 + r * std::cos(b)) * std::sin(a), r * std::sin(b);
      const auto id = [&](int u, int v) {
        return static_cast<std::uint32_t>(((u + n) % n) * m + (v + m) % m);
      };
      c.topology.face_sizes.push_back(4);
      for (auto v : {id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)})
        c.topology.face_vertices.push_back(v);
    }
  c.tags.scheme = Scheme::CatmullClark;
  c.tags.scheme_given = true;
  return c;
}

Bits random_bits(DetRng& rng, std::size_t k) {
  Bits b(k);
  for (auto& x : b) x = static_cast<std::uint8_t>(rng.below(2));
  return b;
}

/// Binomial(k, 1/2) probability of exactly m.
double binomial_pmf(std::size_t k, std::size_t m) {
  return std::exp(std::lgamma(k + 1.0) - std::lgamma(m + 1.0) - std::lgamma(k - m + 1.0) -
                  static_cast<double>(k) * std::log(2.0));
}

/// Runs f(i) for i in [0, n) on `jobs` threads, in contiguous blocks.
template <class F>
void parallel(std::size_t n, int jobs, const F& f) {
  std::vector<std::thread> pool;
  const std::size_t per = (n + static_cast<std::size_t>(jobs) - 1) / static_cast<std::size_t>(jobs);
  for (int j = 0; j < jobs; ++j) {
    const std::size_t b = std::min(n, per * static_cast<std::size_t>(j)), e = std::min(n, b + per);
    if (b < e)
      pool.emplace_back([&f, b, e] {
        for (std::size_t i = b; i < e; ++i) f(i);
      });
  }
  for (auto& th : pool) th.join();
}

DetRng trial_rng(std::uint64_t seed, int scenario, std::size_t t) {
  std::uint64_t s =
      seed ^ (0x9e3779b97f4a7c15ull * (t + 1)) ^ (static_cast<std::uint64_t>(scenario) << 56);
  return DetRng(splitmix64(s));
}

/// Tessellated suspects: `suspects` synchronisations, each checked with `keys` random records.
std::vector<Trial> tessellation_trials(const Cage& cage, const Prepared& prep, std::size_t suspects,
                                       std::size_t keys, std::uint64_t seed, int jobs) {
  std::vector<Correspondence> corr(suspects);
  const Cage dense = subdivide_mesh(cage, 1);
  parallel(suspects, jobs, [&](std::size_t s) {
    DetRng rng = trial_rng(seed, 3, s);
    const Positions noisy = noise_symmetric(dense.positions, 0.001, rng);
    corr[s] = correspond(cage, dense.topology, noisy, Align::Affine);
  });
  std::vector<Trial> out(suspects * keys);
  parallel(out.size(), jobs, [&](std::size_t t) {
    const Correspondence& c = corr[t / keys];
    DetRng rng = trial_rng(seed ^ 0x7e55u, 3, t);
    const Bytes key = rng.bytes(32);
    const Bits message = random_bits(rng, prep.plan.bits);
    if (!c.found) {
      out[t].corresponded = false;
      return;
    }
    // verify_cage's steps after correspondence: every candidate map, Bonferroni, threshold.
    Extraction e = extract(prep.plan, prep.analysis, c.positions, key, message);
    for (const Positions& alt : c.alternatives) {
      Extraction x = extract(prep.plan, prep.analysis, alt, key, message);
      if (x.false_alarm_probability < e.false_alarm_probability) e = x;
    }
    const double fap =
        std::min(1.0, e.false_alarm_probability * static_cast<double>(1 + c.alternatives.size()));
    out[t] = {e.bits_matched, fap, fap < kDefaultThreshold, true};
  });
  return out;
}

/// Upper tail of the chi-square distribution with `dof` degrees of freedom: Q(dof/2, x/2), the
/// regularised upper incomplete gamma function (series below a + 1, continued fraction above;
/// Numerical Recipes' method, our code).
double chi2_p_value(double x, int dof) {
  if (dof <= 0 || x <= 0) return 1.0;
  const double a = dof / 2.0, z = x / 2.0, lg = std::lgamma(a);
  if (z < a + 1) {
    double sum = 1.0 / a, term = sum;
    for (int n = 1; n < 500 && std::abs(term) > 1e-15 * std::abs(sum); ++n) {
      term *= z / (a + n);
      sum += term;
    }
    return 1.0 - sum * std::exp(-z + a * std::log(z) - lg);
  }
  double b = z + 1 - a, c = 1e300, d = 1 / b, h = d;
  for (int i = 1; i < 500; ++i) {
    const double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < 1e-300) d = 1e-300;
    c = b + an / c;
    if (std::abs(c) < 1e-300) c = 1e-300;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < 1e-15) break;
  }
  return std::exp(-z + a * std::log(z) - lg) * h;
}

/// One scenario's trials on one cage, split over `jobs` threads (trial i always uses the same
/// random stream, so the results do not depend on the split).
std::vector<Trial> run_trials(const Cage& cage, const Prepared& prep, int scenario,
                              std::size_t trials, std::uint64_t seed, int jobs) {
  std::vector<Trial> out(trials);
  parallel(trials, jobs, [&](std::size_t t) {
    DetRng rng = trial_rng(seed, scenario, t);
    const Bytes key = rng.bytes(32);
    CageRecord rec;
    rec.original = cage;
    rec.label = cage.name;
    rec.plan = prep.plan;
    rec.normalisation = prep.analysis.normalisation;
    rec.message = random_bits(rng, prep.plan.bits);
    Positions suspect;
    if (scenario == 0) {
      suspect = noise_symmetric(cage.positions, 0.002, rng);
    } else if (scenario == 1) {
      const Bytes other = rng.bytes(32);
      suspect = embed_positions(cage, prep, random_bits(rng, prep.plan.bits), other);
    } else {
      suspect = cage.positions;
    }
    const CageVerdict v = verify_cage(rec, prep.analysis, cage.topology, suspect, key,
                                      Align::Affine, kDefaultThreshold);
    out[t] = {v.extraction.bits_matched, v.extraction.false_alarm_probability, v.detected,
              v.correspondence != "none"};
  });
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t trials = 10000, tess_trials = 10000, keys_per_suspect = 100;
  std::uint64_t seed = 2007;
  int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string out_dir = "results/false_alarm";
  std::vector<std::string> paths;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "false_alarm: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--trials")
      trials = std::stoul(value());
    else if (a == "--tess-trials")
      tess_trials = std::stoul(value());
    else if (a == "--keys-per-suspect")
      keys_per_suspect = std::max<std::size_t>(1, std::stoul(value()));
    else if (a == "--seed")
      seed = std::stoull(value());
    else if (a == "--jobs")
      jobs = std::max(1, std::stoi(value()));
    else if (a == "--out")
      out_dir = value();
    else if (a == "--help" || a == "-h") {
      std::printf(
          "usage: false_alarm [--trials N] [--tess-trials N] [--keys-per-suspect K] [--seed S] "
          "[--jobs J] [--out DIR] [cage...]\n");
      return 0;
    } else
      paths.push_back(a);
  }
  try {
    std::vector<Cage> cages;
    if (paths.empty()) {
      const std::string samples = std::string(CAGEMARK_SOURCE_DIR) + "/samples/";
      paths = {samples + "vase.obj", samples + "blob.obj"};
      cages.push_back(torus(24, 16));
    }
    for (const auto& p : paths) cages.push_back(read_cage(p).cage);
    for (Cage& c : cages)
      if (!c.tags.scheme_given) {
        bool tris = true;
        for (auto s : c.topology.face_sizes) tris = tris && s == 3;
        c.tags.scheme = tris ? Scheme::Loop : Scheme::CatmullClark;
      }
    fs::create_directories(out_dir);
    std::ofstream summary(out_dir + "/summary.csv"), bits(out_dir + "/matched_bits.csv"),
        calib(out_dir + "/calibration.csv");
    summary
        << "scenario,suspect,cage,vertices,bits,trials,no_correspondence,detected,observed_rate,"
           "stated_bound,mean_matched,expected_mean,chi2,chi2_dof,chi2_p,max_matched\n";
    bits << "scenario,cage,matched,observed,expected_binomial\n";
    calib << "scenario,cage,threshold,observed_fraction_below,binomial_fraction_below,trials\n";
    std::printf("%-11s %-8s %6s %8s %9s %12s %12s %8s %8s\n", "scenario", "cage", "bits", "trials",
                "detected", "mean_match", "chi2/dof", "chi2_p", "max");
    for (int s = 0; s < kScenarios_n; ++s) {
      // The exact copy is deterministic: a few trials say all there is.
      const std::size_t n_trials = s == 2 ? std::min<std::size_t>(trials / cages.size() + 1, 200)
                                          : (trials + cages.size() - 1) / cages.size();
      const std::size_t n_suspects =
          (tess_trials + cages.size() * keys_per_suspect - 1) / (cages.size() * keys_per_suspect);
      if (s == 3 && tess_trials == 0) continue;
      for (const Cage& cage : cages) {
        const Prepared prep = prepare_cage(cage, WatermarkOptions{});
        std::vector<Trial> r =
            s == 3 ? tessellation_trials(cage, prep, n_suspects, keys_per_suspect, seed, jobs)
                   : run_trials(cage, prep, s, n_trials, seed, jobs);
        // Statistics over the trials that extracted something; the others are never detected.
        const std::size_t all = r.size();
        r.erase(std::remove_if(r.begin(), r.end(), [](const Trial& t) { return !t.corresponded; }),
                r.end());
        const std::size_t no_corr = all - r.size();
        if (r.empty()) r.push_back(Trial{});
        const std::size_t k = prep.plan.bits;
        std::vector<std::size_t> hist(k + 1, 0);
        std::size_t detected = 0, max_matched = 0;
        double mean = 0;
        for (const Trial& t : r) {
          ++hist[t.matched];
          detected += t.detected;
          mean += static_cast<double>(t.matched);
          max_matched = std::max(max_matched, t.matched);
        }
        mean /= static_cast<double>(r.size());
        // Pearson chi-square over bins with an expected count >= 5 (the tails pooled).
        double chi2 = 0, lo_obs = 0, lo_exp = 0, hi_obs = 0, hi_exp = 0;
        int dof = -1;
        for (std::size_t m = 0; m <= k; ++m) {
          const double e = static_cast<double>(r.size()) * binomial_pmf(k, m);
          bits << kScenarios[s].name << ',' << cage.name << ',' << m << ',' << hist[m] << ',' << e
               << '\n';
          if (e >= 5) {
            chi2 += (hist[m] - e) * (hist[m] - e) / e;
            ++dof;
          } else if (m < k / 2) {
            lo_obs += static_cast<double>(hist[m]);
            lo_exp += e;
          } else {
            hi_obs += static_cast<double>(hist[m]);
            hi_exp += e;
          }
        }
        for (auto [o, e] : {std::pair{lo_obs, lo_exp}, std::pair{hi_obs, hi_exp}})
          if (e > 0) {
            chi2 += (o - e) * (o - e) / e;
            ++dof;
          }
        for (double t : {0.5, 0.1, 0.01, 1e-3, 1e-4, 1e-6}) {
          std::size_t below = 0;
          for (const Trial& x : r) below += x.fap < t;
          // Under the model: P[FAP < t] = P[matched >= m*], m* the least count whose FAP is < t.
          double model = 0;
          for (std::size_t m = 0; m <= k; ++m)
            if (false_alarm_probability(m, k) < t) model += binomial_pmf(k, m);
          calib << kScenarios[s].name << ',' << cage.name << ',' << t << ','
                << static_cast<double>(below) / static_cast<double>(r.size()) << ',' << model << ','
                << r.size() << '\n';
        }
        summary << kScenarios[s].name << ",\"" << kScenarios[s].suspect << "\"," << cage.name << ','
                << cage.num_vertices() << ',' << k << ',' << all << ',' << no_corr << ','
                << detected << ',' << static_cast<double>(detected) / static_cast<double>(all)
                << ',' << kDefaultThreshold << ',' << mean << ',' << k / 2.0 << ',' << chi2 << ','
                << dof << ',' << chi2_p_value(chi2, dof) << ',' << max_matched << '\n';
        std::printf(
            "%-11s %-8s %6zu %8zu %9zu %12.3f %12.2f %8.3f %8zu  (%zu without correspondence)\n",
            kScenarios[s].name, cage.name.c_str(), k, all, detected, mean,
            dof > 0 ? chi2 / dof : 0.0, chi2_p_value(chi2, dof), max_matched, no_corr);
        std::fflush(stdout);
      }
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "false_alarm: %s\n", e.what());
    return static_cast<int>(e.code());
  }
  return 0;
}
