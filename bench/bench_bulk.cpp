// Bulk verification throughput: 1,000 suspects — byte copies, moved/relabelled,
// noised + quantised, Draco round trips, tessellated copies and unrelated meshes — against
// registries of 1k real records (100 assets x 10 recipients, marked by the batch embed), then
// 10k and 100k records (the 1k plus synthesised decoy records: real, authenticated records of
// synthesised cages, each with its signatures). Writes results/bulk/*.csv and summary.md.
// Not a Google Benchmark: each measurement is one whole bulk run, as a user would time it.
//
// Two kinds of decoys (--registry-kind):
//   adversarial  deformed variants of the real assets' own small base cages: thousands of
//                near-identical shapes of the same topologies (a registry flooded with
//                look-alikes);
//   distinct     procedural shapes of their own (bumpy tori of 70..216 vertices, 54 topologies):
//                a registry of many different assets.
//
// Usage: bench_bulk [--out results/bulk] [--work DIR] [--sizes 1000,10000,100000] [--jobs 2]
//                   [--suspects 1000] [--assets 100] [--recipients 10]
//                   [--suspects-per-size 1000,1000,300]  (a spread subset of the suspects per size)
//                   [--registry-kind adversarial|distinct]
#include <sys/resource.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "bulk/batch_embed.h"
#include "bulk/bulk_verify.h"
#include "core/file_io.h"
#include "core/version.h"
#include "formats/asset.h"
#include "formats/draco/draco_attack.h"
#include "registry/registry.h"
#include "spectral/digest.h"
#include "watermark/mark.h"

using namespace cagemark;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

Cage load(const std::string& path) {
  Cage c = read_asset(path)->meshes.at(0).cage;
  if (!c.tags.scheme_given) {
    bool tris = true;
    for (auto s : c.topology.face_sizes) tris = tris && s == 3;
    c.tags.scheme = tris ? Scheme::Loop : Scheme::CatmullClark;
    c.tags.scheme_given = true;
  }
  return c;
}

/// A smooth random deformation: anisotropic scale, a bend and a twist, all of `strength`.
Positions deform(const Positions& p, DetRng& rng, double strength) {
  const BoundingBox b = bounding_box(p);
  const double side = b.largest_side();
  const Eigen::Vector3d s(std::exp(rng.uniform(-strength, strength)),
                          std::exp(rng.uniform(-strength, strength)),
                          std::exp(rng.uniform(-strength, strength)));
  const double bend = rng.uniform(-strength, strength), twist = rng.uniform(-strength, strength);
  Positions out(p.rows(), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    Eigen::Vector3d x = (p.row(i).transpose() - b.center()) / side;
    x.x() += bend * x.y() * x.y();
    const double a = twist * x.z(), c = std::cos(a), sn = std::sin(a);
    x = Eigen::Vector3d(c * x.x() - sn * x.y(), sn * x.x() + c * x.y(), x.z());
    out.row(i) = (s.cwiseProduct(x) * side).transpose();
  }
  return out;
}

/// A distinct asset: a torus of u x v quads (u 10..18, v 7..12: 70..216 vertices, enough for 32
/// bits) with random tube radius, three random periodic bumps and an anisotropic stretch.
Cage distinct_shape(DetRng& r) {
  const std::size_t u = 10 + r.below(9), v = 7 + r.below(6);
  const double tube = r.uniform(0.25, 0.55);
  double amp[3], fu[3], fv[3], phase[3];
  for (int k = 0; k < 3; ++k) {
    amp[k] = r.uniform(0.0, 0.25);
    fu[k] = static_cast<double>(1 + r.below(3));
    fv[k] = static_cast<double>(r.below(3));
    phase[k] = r.uniform(0.0, 6.283185307179586);
  }
  const Eigen::Vector3d stretch(std::exp(r.uniform(-0.5, 0.5)), std::exp(r.uniform(-0.5, 0.5)),
                                std::exp(r.uniform(-0.5, 0.5)));
  Cage c;
  c.name = "torus";
  c.topology.num_vertices = u * v;
  c.positions.resize(static_cast<Eigen::Index>(u * v), 3);
  for (std::size_t i = 0; i < u; ++i)
    for (std::size_t j = 0; j < v; ++j) {
      const double th = 6.283185307179586 * static_cast<double>(i) / static_cast<double>(u),
                   ph = 6.283185307179586 * static_cast<double>(j) / static_cast<double>(v);
      double rad = tube;
      for (int k = 0; k < 3; ++k) rad *= 1 + amp[k] * std::sin(fu[k] * th + fv[k] * ph + phase[k]);
      const Eigen::Vector3d x((1 + rad * std::cos(ph)) * std::cos(th),
                              (1 + rad * std::cos(ph)) * std::sin(th), rad * std::sin(ph));
      c.positions.row(static_cast<Eigen::Index>(i * v + j)) = stretch.cwiseProduct(x).transpose();
    }
  for (std::size_t i = 0; i < u; ++i)
    for (std::size_t j = 0; j < v; ++j) {
      const std::size_t i1 = (i + 1) % u, j1 = (j + 1) % v;
      c.topology.face_sizes.push_back(4);
      for (std::size_t q : {i * v + j, i1 * v + j, i1 * v + j1, i * v + j1})
        c.topology.face_vertices.push_back(static_cast<std::uint32_t>(q));
    }
  c.tags.scheme = Scheme::CatmullClark;
  c.tags.scheme_given = true;
  return c;
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void write_cage(const Cage& c, AssetFormat f, const std::string& path) {
  fs::create_directories(fs::path(path).parent_path());
  for (const WrittenFile& w : serialize_asset({c}, f, path)) write_file_atomic(w.path, w.bytes);
}

struct Expect {
  std::string category, asset, recipient;  // asset empty: unrelated
};

struct Args {
  std::string out = "results/bulk", work;
  std::vector<std::size_t> sizes = {1000, 10000, 100000};
  int jobs = 2;
  std::size_t suspects = 1000, assets = 100, recipients = 10;
  std::vector<std::size_t> per_size;  ///< suspects measured at each size (default: all)
  std::string kind = "adversarial";   ///< decoys: "adversarial" (look-alikes) or "distinct"
  bool reuse = false;  ///< keep the work folder's registries from an earlier run (same options)
};

double load1() {
  std::ifstream f("/proc/loadavg");
  double l = 0;
  f >> l;
  return l;
}

std::string machine() {
  std::ifstream f("/proc/cpuinfo");
  std::string line, model;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return std::to_string(std::thread::hardware_concurrency()) + " cores, " + model;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--out")
      a.out = v;
    else if (k == "--work")
      a.work = v;
    else if (k == "--jobs")
      a.jobs = std::stoi(v);
    else if (k == "--suspects")
      a.suspects = std::stoul(v);
    else if (k == "--assets")
      a.assets = std::stoul(v);
    else if (k == "--recipients")
      a.recipients = std::stoul(v);
    else if (k == "--reuse")
      a.reuse = v == "1" || v == "yes";
    else if (k == "--registry-kind") {
      a.kind = v;
      if (v != "adversarial" && v != "distinct") {
        std::cerr << "--registry-kind: adversarial or distinct\n";
        return 2;
      }
    } else if (k == "--suspects-per-size") {
      std::stringstream ss(v);
      for (std::string t; std::getline(ss, t, ',');) a.per_size.push_back(std::stoul(t));
    } else if (k == "--sizes") {
      a.sizes.clear();
      std::stringstream ss(v);
      for (std::string t; std::getline(ss, t, ',');) a.sizes.push_back(std::stoul(t));
    } else {
      std::cerr << "unknown option " << k << "\n";
      return 2;
    }
  }
  if (a.work.empty()) a.work = (fs::temp_directory_path() / "cagemark_bench_bulk").string();
  if (!a.reuse) fs::remove_all(a.work);
  fs::create_directories(a.work);
  fs::create_directories(a.out);
  const std::string data = CAGEMARK_TEST_DATA;
  const std::string key_text = "bench-bulk-key-0123456789abcdef";
  const Bytes key(key_text.begin(), key_text.end());
  const std::string w = a.work;

  // ---- base cages: the samples and OpenSubdiv's cages of 70..800 vertices ----
  std::vector<std::pair<std::string, Cage>> bases;
  bases.push_back({"vase", load(std::string(CAGEMARK_SOURCE_DIR) + "/samples/vase.obj")});
  bases.push_back({"blob", load(std::string(CAGEMARK_SOURCE_DIR) + "/samples/blob.obj")});
  // Not catmark_pole64: its 64-fold symmetry has more automorphisms than correspond() tries.
  for (const char* n : {"catmark_pawn", "catmark_rook", "catmark_helmet", "catmark_righthanded",
                        "catmark_single_crease", "catmark_xord_interior", "loop_xord_interior"})
    if (fs::exists(data + "/opensubdiv/" + n + ".obj"))
      bases.push_back({n, load(data + "/opensubdiv/" + n + ".obj")});
  std::vector<std::pair<std::string, Cage>> others;  // never registered: unrelated suspects
  for (const char* n : {"catmark_bishop", "catmark_car", "loop_icos_semisharp",
                        "catmark_cubes_semisharp", "catmark_toroidal_tet", "catmark_edgenone"})
    if (fs::exists(data + "/opensubdiv/" + n + ".obj"))
      others.push_back({n, load(data + "/opensubdiv/" + n + ".obj")});
  std::cerr << "bench_bulk: " << bases.size() << " base cages, " << others.size()
            << " unrelated ones\n";

  // ---- 1k real records: `assets` deformed variants x `recipients`, by the batch embed ----
  DetRng rng(2007);
  for (std::size_t i = 0; i < a.assets; ++i) {
    const auto& [name, base] = bases[i % bases.size()];
    Cage c = base;
    if (i >= bases.size()) c.positions = deform(base.positions, rng, 0.35);
    write_cage(c, AssetFormat::Obj, w + "/assets/" + name + "/v" + std::to_string(i) + ".obj");
  }
  const std::string reg1k = w + "/registry-1k.db";
  BatchEmbedOptions bo;
  bo.input_root = w + "/assets";
  bo.registry = reg1k;
  bo.embed.key = key;
  bo.embed.distortion = false;
  bo.check_marks = false;  // fresh assets: the batch is timed without the re-mark check
  bo.jobs = a.jobs;
  const auto t_embed = Clock::now();
  std::size_t marked = 0;
  if (a.reuse && fs::exists(reg1k)) {
    marked = Registry(reg1k, false).size();
    std::cerr << "bench_bulk: reusing " << reg1k << " (" << marked << " records)\n";
  }
  for (std::size_t r = 0; r < a.recipients && !(a.reuse && marked > 0); ++r) {
    bo.output_root = w + "/out/r" + std::to_string(r);
    bo.recipient = "recipient-" + std::to_string(r);
    const BatchEmbedResult res = run_batch_embed(bo);
    marked += res.counts.count("marked") ? res.counts.at("marked") : 0;
    for (const BatchFile& f : res.files)
      if (f.status != "marked")
        std::cerr << "  " << f.relative << ": " << f.status << " " << f.detail << "\n";
  }
  const double embed_s = seconds_since(t_embed);
  std::cerr << "bench_bulk: " << marked << " records in " << embed_s << " s\n";

  // ---- suspects ----
  std::vector<std::string> suspects;
  std::map<std::string, Expect> expect;
  std::vector<fs::path> outputs;
  for (const auto& e : fs::recursive_directory_iterator(w + "/out"))
    if (e.path().extension() == ".obj") outputs.push_back(e.path());
  std::sort(outputs.begin(), outputs.end());
  const char* cats[] = {"copy", "moved", "noise", "draco", "tessellated", "unrelated"};
  const double share[] = {0.15, 0.25, 0.15, 0.15, 0.10, 0.20};
  std::size_t made = 0;
  for (int ci = 0; ci < 6; ++ci) {
    const std::size_t n =
        ci == 5 ? a.suspects - made : static_cast<std::size_t>(std::lround(share[ci] * a.suspects));
    for (std::size_t k = 0; k < n; ++k, ++made) {
      const std::string cat = cats[ci];
      const std::string base = w + "/suspects/" + cat + "/" + std::to_string(made);
      if (cat == "unrelated") {
        // Never-registered shapes: other cages, deformed, and fresh deformations of the bases.
        const auto& [name, c0] = k % 2 ? others[k % others.size()] : bases[k % bases.size()];
        Cage c = c0;
        c.positions = deform(c0.positions, rng, 0.5);
        write_cage(c, AssetFormat::Obj, base + ".obj");
        suspects.push_back(base + ".obj");
        expect[base + ".obj"] = {cat, "", ""};
        continue;
      }
      const fs::path src = outputs[rng.below(outputs.size())];
      const std::string rel =
          src.lexically_relative(w + "/out").generic_string();  // r3/blob/v1.obj
      const std::string recipient = "recipient-" + rel.substr(1, rel.find('/') - 1);
      const std::string asset = rel.substr(rel.find('/') + 1);
      Cage c = read_asset(src.string())->meshes.at(0).cage;
      std::string path = base + ".obj";
      if (cat == "copy") {
        fs::create_directories(fs::path(path).parent_path());
        fs::copy_file(src, path, fs::copy_options::overwrite_existing);
      } else if (cat == "moved") {
        const Reordered r = reorder(
            c.topology,
            random_similarity(rng, bounding_box(c.positions).largest_side()).apply(c.positions),
            rng);
        c.topology = r.topology;
        c.positions = r.positions;
        c.tags = SubdivTags{};
        write_cage(c, AssetFormat::Obj, path);
      } else if (cat == "noise") {
        c.positions = quantize(noise_symmetric(c.positions, 0.001, rng), 14);
        path = base + ".ply";
        write_cage(c, AssetFormat::Ply, path);
      } else if (cat == "draco") {
        const DracoRoundTrip d = draco_roundtrip(c.topology, c.positions, 14);
        c.topology = d.topology;
        c.positions =
            random_similarity(rng, bounding_box(d.positions).largest_side()).apply(d.positions);
        c.tags = SubdivTags{};
        write_cage(c, AssetFormat::Obj, path);
      } else {  // tessellated: one subdivision step, moved
        Cage s = subdivide_mesh(c, 1);
        s.positions =
            random_similarity(rng, bounding_box(s.positions).largest_side()).apply(s.positions);
        write_cage(s, AssetFormat::Obj, path);
      }
      suspects.push_back(path);
      expect[path] = {cat, asset, recipient};
    }
  }
  std::cerr << "bench_bulk: " << suspects.size() << " suspects\n";

  // ---- registries of growing size ----
  const std::string mach = machine();
  std::ofstream thr(a.out + "/throughput.csv"), cat_csv(a.out + "/categories.csv"),
      build(a.out + "/registry_build.csv");
  thr << "registry_records,suspects,jobs,wall_s,suspects_per_s,cage_sized_per_s,cage_sized_p50_ms,"
         "mean_index_ms,detected,correct,false_positives,missed,errors,load_before,load_after,"
         "check_cpu_s,cpu_s,cpu_suspects_per_s,registry_kind,machine\n";
  cat_csv << "registry_records,category,suspects,detected,correct,false_positives,mean_ms,p50_ms,"
             "p95_ms,mean_index_ms,mean_records_tried,mean_groups_tried,mean_load_ms,mean_fit_ms,"
             "mean_register_ms,mean_sync_ms,mean_decode_ms,mean_synchronisations\n";
  build << "registry_records,added,build_s,file_mb\n";
  build << marked << "," << marked << "," << embed_s << "," << fs::file_size(reg1k) / 1048576.0
        << "\n";
  std::ostringstream md;
  md << "| registry records | suspects | suspects/s (wall, " << a.jobs
     << " threads) | suspects/s (CPU time, " << a.jobs
     << " cores) | registry check (CPU s, once per run) | suspects/s (cage-sized) | median ms "
        "(cage-sized) | index ms/suspect | correct "
        "| false positives | missed | mean ms: copy / moved / noise / draco / tessellated / "
        "unrelated | load before/after |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";

  const std::vector<std::pair<std::string, Cage>> decoy_bases = [&] {
    std::vector<std::pair<std::string, Cage>> v;
    for (const auto& b : bases)
      if (b.second.num_vertices() >= 70 && b.second.num_vertices() <= 170) v.push_back(b);
    return v;
  }();
  std::string current = reg1k;
  std::size_t have = marked, decoy_seed = 0;
  for (std::size_t si = 0; si < a.sizes.size(); ++si) {
    const std::size_t size = a.sizes[si];
    const std::string next = w + "/registry-" + a.kind + "-" + std::to_string(size) + ".db";
    if (size > have && a.reuse && fs::exists(next)) {
      std::cerr << "bench_bulk: reusing " << next << "\n";
      decoy_seed += size - have;
      have = size;
      current = next;
    } else if (size > have) {
      // Decoys: real authenticated records of synthesised cages (no files: the record is all
      // the registry needs), added by `jobs` threads at once like parallel pipeline jobs.
      fs::copy_file(current, next, fs::copy_options::overwrite_existing);
      const auto t0 = Clock::now();
      Registry reg(next, false);
      const std::size_t add = size - have;
      tbb::task_arena arena(a.jobs);
      arena.execute([&] {
        tbb::parallel_for(std::size_t(0), add, [&](std::size_t j) {
          const std::size_t id = decoy_seed + j;
          DetRng r(0xdec0 + id);
          std::string name = "torus";
          Cage c;
          if (a.kind == "distinct") {
            c = distinct_shape(r);
          } else {
            const auto& [base_name, base] = decoy_bases[id % decoy_bases.size()];
            name = base_name;
            c = base;
            c.positions = deform(base.positions, r, 0.8);
          }
          WatermarkOptions wo;
          const Prepared pr = prepare_cage(c, wo);
          Record rec;
          rec.tool_version = tool_version();
          rec.key_id = key_id(key);
          rec.asset_format = "obj";
          rec.input_path = "decoys/" + name + "/" + std::to_string(id) + ".obj";
          rec.input_sha256 = to_hex(sha256("decoy-input-" + std::to_string(id)));
          rec.output_path = "decoys-out/" + name + "/" + std::to_string(id) + ".obj";
          CageRecord cr;
          cr.label = name;
          cr.original = c;
          cr.normalisation = pr.analysis.normalisation;
          cr.plan = pr.plan;
          cr.message = recipient_message(key, "decoy-" + std::to_string(id), wo.bits);
          cr.basis_solver = pr.analysis.basis.solver;
          cr.basis_digest = basis_digest(pr.analysis.basis, pr.plan.used());
          const Positions m = embed_positions(c, pr, cr.message, key);
          rec.output_sha256 =
              to_hex(sha256(m.data(), static_cast<std::size_t>(m.size()) * sizeof(double)));
          rec.cages.push_back(std::move(cr));
          const std::string text = serialize_record(rec, key);
          const std::vector<Positions> marked{m};
          reg.add(text, rec, rec.input_path, "decoy-" + std::to_string(id), &marked);
        });
      });
      decoy_seed += add;
      have = size;
      current = next;
      build << size << "," << add << "," << seconds_since(t0) << ","
            << fs::file_size(next) / 1048576.0 << "\n"
            << std::flush;
      std::cerr << "bench_bulk: registry of " << size << " records (" << add << " decoys in "
                << seconds_since(t0) << " s)\n";
    }
    // ---- the measurement: one bulk verify over every suspect ----
    BulkVerifyOptions vo;
    // A subset spread evenly over the whole list keeps the category mix.
    const std::size_t want =
        si < a.per_size.size() ? std::min(a.per_size[si], suspects.size()) : suspects.size();
    for (std::size_t j = 0; j < want; ++j)
      vo.suspects.push_back(suspects[j * suspects.size() / want]);
    const double load_before = load1();
    vo.registry = current;
    vo.identify.key = key;
    vo.jobs = a.jobs;
    std::map<std::string, std::vector<double>> times;
    std::map<std::string, std::size_t> n, det, ok, fp;
    std::map<std::string, double> tried, groups, syncs, index_ms;
    const char* stages[] = {"load", "fit", "register", "sync", "decode"};
    std::map<std::string, std::map<std::string, double>> stage_ms;  // category -> stage -> sum
    std::size_t errors = 0;
    // Bulk verify first checks the whole registry's tamper-evident log (every record text hashed
    // and read): a cost per run, not per suspect, timed here on its own (one thread) and taken
    // out of the identification rate below.
    double check_cpu_s = 0;
    {
      Registry reg(current, false);
      const double c0 = cpu_seconds();
      if (!reg.check().ok()) std::cerr << "bench_bulk: " << current << " fails its check\n";
      check_cpu_s = cpu_seconds() - c0;
    }
    const double cpu_before = cpu_seconds();
    const BulkVerifySummary s = run_bulk_verify(vo, [&](const SuspectResult& r) {
      const Expect& e = expect[r.suspect];
      ++n[e.category];
      times[e.category].push_back(r.time_ms);
      tried[e.category] += static_cast<double>(r.id.records_tried);
      groups[e.category] += static_cast<double>(r.id.groups_tried);
      syncs[e.category] += static_cast<double>(r.id.synchronisations);
      index_ms[e.category] += r.id.index_ms;
      for (const auto& [stage, ms] : r.id.stage_ms) stage_ms[e.category][stage] += ms;
      if (r.failed) {
        ++errors;
        std::cerr << "  error " << r.suspect << ": " << r.error << "\n";
        return;
      }
      if (!r.id.detected) {
        if (!e.asset.empty())
          std::cerr << "  missed " << r.suspect << " (" << e.asset << ", " << e.recipient
                    << "): " << r.to_json(vo.identify.threshold).dump() << "\n";
        return;
      }
      ++det[e.category];
      if (e.asset.empty())
        ++fp[e.category];
      else if (r.id.asset == e.asset && r.id.recipient == e.recipient)
        ++ok[e.category];
    });
    const double load_after = load1();
    // CPU time of the whole run (every thread): the rate a dedicated `jobs`-core machine would
    // reach, whatever else the shared machine ran meanwhile.
    const double cpu_s = cpu_seconds() - cpu_before - check_cpu_s;
    const double cpu_rate = cpu_s > 0 ? static_cast<double>(s.suspects) / (cpu_s / a.jobs) : 0;
    std::size_t correct = 0, false_pos = 0, expected_det = 0;
    double cage_ms = 0, cage_n = 0, all_index = 0;
    std::vector<double> cage_times;
    std::string per_cat;
    for (const char* c : cats) {
      std::vector<double>& t = times[c];
      std::sort(t.begin(), t.end());
      double mean = 0;
      for (double x : t) mean += x;
      mean /= std::max<std::size_t>(1, t.size());
      const double p50 = t.empty() ? 0 : t[t.size() / 2],
                   p95 = t.empty() ? 0 : t[std::min(t.size() - 1, t.size() * 95 / 100)];
      cat_csv << size << "," << c << "," << n[c] << "," << det[c] << "," << ok[c] << "," << fp[c]
              << "," << mean << "," << p50 << "," << p95 << ","
              << index_ms[c] / std::max<std::size_t>(1, n[c]) << ","
              << tried[c] / std::max<std::size_t>(1, n[c]) << ","
              << groups[c] / std::max<std::size_t>(1, n[c]);
      for (const char* st : stages)
        cat_csv << "," << stage_ms[c][st] / static_cast<double>(std::max<std::size_t>(1, n[c]));
      cat_csv << "," << syncs[c] / static_cast<double>(std::max<std::size_t>(1, n[c])) << "\n";
      correct += ok[c];
      all_index += index_ms[c];
      false_pos += fp[c];
      if (std::string(c) != "unrelated") expected_det += n[c];
      if (std::string(c) != "tessellated") {
        for (double x : t) cage_ms += x;
        cage_times.insert(cage_times.end(), t.begin(), t.end());
        cage_n += static_cast<double>(t.size());
      }
      char buf[32];
      std::snprintf(buf, sizeof buf, "%s%.0f", per_cat.empty() ? "" : " / ", mean);
      per_cat += buf;
    }
    // Cage-sized rate: the workers' time on those suspects, spread over the `jobs` threads.
    const double cage_rate = cage_ms > 0 ? cage_n / (cage_ms / 1000.0 / a.jobs) : 0;
    const double mean_index = all_index / std::max<std::size_t>(1, s.suspects);
    std::sort(cage_times.begin(), cage_times.end());
    const double cage_p50 = cage_times.empty() ? 0 : cage_times[cage_times.size() / 2];
    thr << size << "," << s.suspects << "," << a.jobs << "," << s.elapsed_s << ","
        << s.suspects / s.elapsed_s << "," << cage_rate << "," << cage_p50 << "," << mean_index
        << "," << s.detected << "," << correct << "," << false_pos << "," << expected_det - correct
        << "," << errors << "," << load_before << "," << load_after << "," << check_cpu_s << ","
        << cpu_s << "," << cpu_rate << "," << a.kind << ",\"" << mach << "\"\n"
        << std::flush;
    cat_csv << std::flush;
    char line[512];
    std::snprintf(line, sizeof line,
                  "| %zu | %zu | %.1f | %.1f | %.1f | %.1f | %.0f | %.2f | %zu/%zu | %zu | %zu | "
                  "%s | %.1f / %.1f |\n",
                  size, s.suspects, s.suspects / s.elapsed_s, cpu_rate, check_cpu_s, cage_rate,
                  cage_p50, mean_index, correct, expected_det, false_pos, expected_det - correct,
                  per_cat.c_str(), load_before, load_after);
    md << line;
    std::cerr << "bench_bulk: " << size << " records: " << s.suspects / s.elapsed_s
              << " suspects/s (" << cpu_rate << " by CPU time), " << correct << "/" << expected_det
              << " correct, " << false_pos << " false positives\n";
  }
  std::ofstream(a.out + "/summary.md")
      << "Bulk verify of " << a.suspects << " suspects (or the spread subset in column 2) against "
      << a.kind << " registries, " << a.jobs << " threads, " << mach << ", cagemark "
      << tool_version() << ". Load averages (1 min) are the machine's, shared with other work.\n\n"
      << md.str();
  std::cout << md.str();
  return 0;
}
