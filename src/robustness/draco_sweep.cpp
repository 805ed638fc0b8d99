// The compression sweep. Paired design as in the robustness bench: one message, key and mark
// per (cage, trial), shared by every setting of every attack, so the curves differ only by the
// attack. Suspects go through the verifier's own correspondence (pipeline/suspect.h): Draco
// reorders vertices, and the quantised copy sits in integer grid units.
#include "robustness/draco_sweep.h"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "core/error.h"
#include "formats/asset.h"
#include "formats/draco/draco_attack.h"
#include "pipeline/verify.h"
#include "watermark/mark.h"

namespace cagemark {

namespace {

/// KHR_mesh_quantization as gltfpack writes it (-vp N, integer positions): one uniform grid of
/// 2^N − 1 steps over the largest bounding-box side, origin at the box's minimum corner. The
/// cage read from such a file is in grid units (the scale lives in the node transform).
Positions khr_quantize(const Positions& p, int bits) {
  const BoundingBox bb = bounding_box(p);
  const double steps = std::ldexp(1.0, bits) - 1, side = bb.largest_side();
  Positions q(p.rows(), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (int c = 0; c < 3; ++c) q(i, c) = std::round((p(i, c) - bb.min(c)) / side * steps);
  return q;
}

struct Outcome {
  bool decoded = false, detected = false;
  double bits_matched = 0, correlation = 0;
};

/// Verification exactly as `cagemark verify` does it for one recorded cage (verify_cage:
/// correspondence, alternatives of symmetric cages, global fit, extraction).
Outcome verify_one(const CageRecord& rec, const Prepared& prep, const Topology& st,
                   const Positions& sp, const Bytes& key, Align align) {
  Outcome o;
  const CageVerdict v = verify_cage(rec, prep.analysis, st, sp, key, align, kDefaultThreshold);
  const Extraction& e = v.extraction;
  o.bits_matched = static_cast<double>(e.bits_matched);
  o.decoded = v.correspondence != "none" && e.bits_matched == e.bits_total;
  o.detected = v.detected;
  o.correlation = e.correlation;
  return o;
}

int lowest_passing(const std::vector<DracoSweepRow>& rows, const std::string& asset,
                   const std::string& cage, const std::string& variant, const std::string& attack) {
  std::vector<std::pair<int, double>> pts;
  for (const auto& r : rows)
    if (r.asset == asset && r.cage == cage && r.variant == variant && r.attack == attack)
      pts.emplace_back(r.bits, r.decoded_fraction);
  std::sort(pts.rbegin(), pts.rend());  // finest first
  int lowest = 0;
  for (const auto& [b, f] : pts) {
    if (f < 1.0) break;
    lowest = b;
  }
  return lowest;
}

}  // namespace

std::vector<DracoSweepVariant> draco_sweep_variants() {
  DracoSweepVariant paper{"lff+conv", {}, Align::Similarity};
  paper.options.set_paper();
  DracoSweepVariant ours{"cagemark", {}, Align::Affine};
  return {paper, ours};
}

DracoSweepResult run_draco_sweep(const DracoSweepConfig& cfg,
                                 const std::function<void(std::size_t, std::size_t)>& progress) {
  if (cfg.assets.empty()) throw UsageError("bench-draco needs at least one asset");
  if (cfg.trials == 0) throw UsageError("--trials must be at least 1");
  std::unique_ptr<tbb::global_control> limit;
  if (cfg.jobs > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  static_cast<std::size_t>(cfg.jobs));
  DracoSweepResult result;
  result.trials = cfg.trials;
  result.bits = cfg.bits;
  std::vector<std::unique_ptr<Asset>> assets;
  std::size_t total = 0, done = 0;
  for (const std::string& path : cfg.assets) {
    assets.push_back(read_asset(path));
    total += assets.back()->meshes.size();
  }
  for (std::size_t ai = 0; ai < assets.size(); ++ai) {
    const std::string asset = std::filesystem::path(cfg.assets[ai]).filename().string();
    for (const AssetMesh& m : assets[ai]->meshes) {
      Cage cage = m.cage;
      resolve_default_scheme(cage);
      std::vector<Prepared> prep;
      try {
        validate_cage(cage);
        for (const DracoSweepVariant& v : cfg.variants) {
          WatermarkOptions wo = v.options;
          wo.bits = cfg.bits;
          wo.alpha = cfg.alpha;
          prep.push_back(prepare_cage(cage, wo));
        }
      } catch (const Error& e) {
        result.skipped.push_back(asset + " / " + m.label + ": " + e.what());
        if (progress) progress(++done, total);
        continue;
      }
      const std::size_t nv = cfg.variants.size(), nd = cfg.draco_bits.size(),
                        nq = cfg.quantization_bits.size();
      // outcome[variant][setting][trial], settings = Draco Q then KHR N
      std::vector<std::vector<std::vector<Outcome>>> out(
          nv, std::vector<std::vector<Outcome>>(nd + nq, std::vector<Outcome>(cfg.trials)));
      tbb::parallel_for(std::size_t(0), cfg.trials, [&](std::size_t t) {
        const std::uint64_t base =
            mix_seeds(mix_seeds(cfg.seed, string_seed(asset + "/" + m.label)), t);
        for (std::size_t vi = 0; vi < nv; ++vi) {
          DetRng rng(base);
          Bits msg(cfg.bits);
          for (auto& b : msg) b = static_cast<std::uint8_t>(rng.next_u64() & 1);
          const Bytes key = rng.bytes(32);
          const Positions marked = embed_positions(cage, prep[vi], msg, key);
          const Align align = cfg.variants[vi].align;
          CageRecord rec;
          rec.label = m.label;
          rec.original = cage;
          rec.plan = prep[vi].plan;
          rec.message = msg;
          for (std::size_t s = 0; s < nd; ++s) {
            DracoRoundTrip r = draco_roundtrip(cage.topology, marked, cfg.draco_bits[s]);
            out[vi][s][t] = verify_one(rec, prep[vi], r.topology, r.positions, key, align);
          }
          for (std::size_t s = 0; s < nq; ++s)
            out[vi][nd + s][t] =
                verify_one(rec, prep[vi], cage.topology,
                           khr_quantize(marked, cfg.quantization_bits[s]), key, align);
        }
      });
      for (std::size_t vi = 0; vi < nv; ++vi) {
        for (std::size_t s = 0; s < nd + nq; ++s) {
          DracoSweepRow row;
          row.asset = asset;
          row.cage = m.label;
          row.attack = s < nd ? "draco" : "khr_mesh_quantization";
          row.variant = cfg.variants[vi].name;
          row.bits = s < nd ? cfg.draco_bits[s] : cfg.quantization_bits[s - nd];
          row.vertices = cage.num_vertices();
          row.trials = cfg.trials;
          // Fractions from integer counts: a sum of 1/trials steps (1/6 is not a binary fraction)
          // may fall short of 1 when every trial decoded, and "lowest passing" demands exactly 1.
          const double n = static_cast<double>(cfg.trials);
          std::size_t decoded = 0, detected = 0;
          for (const Outcome& o : out[vi][s]) {
            decoded += o.decoded ? 1 : 0;
            detected += o.detected ? 1 : 0;
            row.mean_bits_matched += o.bits_matched / n;
            row.mean_correlation += o.correlation / n;
          }
          row.decoded_fraction = static_cast<double>(decoded) / n;
          row.detected_fraction = static_cast<double>(detected) / n;
          result.rows.push_back(row);
        }
        DracoSweepSummary sm;
        sm.asset = asset;
        sm.cage = m.label;
        sm.variant = cfg.variants[vi].name;
        sm.vertices = cage.num_vertices();
        sm.lowest_draco = lowest_passing(result.rows, asset, m.label, sm.variant, "draco");
        sm.lowest_quantization =
            lowest_passing(result.rows, asset, m.label, sm.variant, "khr_mesh_quantization");
        result.summary.push_back(sm);
      }
      if (progress) progress(++done, total);
    }
  }
  return result;
}

namespace {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string lowest_text(int b) { return b > 0 ? std::to_string(b) : "never"; }

}  // namespace

std::string draco_sweep_csv(const DracoSweepResult& r) {
  std::ostringstream s;
  s.precision(6);
  s << "asset,cage,vertices,attack,bits,variant,trials,decoded_fraction,detected_fraction,"
       "mean_bits_matched,mean_correlation\n";
  for (const auto& row : r.rows)
    s << csv_field(row.asset) << "," << csv_field(row.cage) << "," << row.vertices << ","
      << row.attack << "," << row.bits << "," << row.variant << "," << row.trials << ","
      << row.decoded_fraction << "," << row.detected_fraction << "," << row.mean_bits_matched << ","
      << row.mean_correlation << "\n";
  return s.str();
}

std::string draco_summary_csv(const DracoSweepResult& r) {
  std::ostringstream s;
  s << "asset,cage,vertices,variant,lowest_draco_bits,lowest_khr_quantization_bits\n";
  for (const auto& m : r.summary)
    s << csv_field(m.asset) << "," << csv_field(m.cage) << "," << m.vertices << "," << m.variant
      << "," << lowest_text(m.lowest_draco) << "," << lowest_text(m.lowest_quantization) << "\n";
  return s.str();
}

std::string draco_summary_markdown(const DracoSweepResult& r) {
  std::ostringstream s;
  s << "| asset | cage | vertices | variant | lowest Draco Q (bits) | lowest KHR_mesh_quantization "
       "(bits) |\n"
    << "|---|---|---:|---|---:|---:|\n";
  for (const auto& m : r.summary)
    s << "| " << m.asset << " | " << m.cage << " | " << m.vertices << " | " << m.variant << " | "
      << lowest_text(m.lowest_draco) << " | " << lowest_text(m.lowest_quantization) << " |\n";
  return s.str();
}

}  // namespace cagemark
