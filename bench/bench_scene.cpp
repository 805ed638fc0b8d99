// Verify of multi-mesh scenes: merged, relabelled, moved, noised copies, unmarked originals and
// unrelated scenes against a record, timed (wall clock, median of --repeat runs).
//
//   bench_scene [--out results/scene] [--work DIR] [--jobs 2] [--repeat 3]
//               [--only truck|scene30|engine]
//
// Assets (built from tests/data by our own code, bench/scene_fixtures.h):
//   truck    the two-mesh Cesium Milk Truck (body of 3 primitives, wheels drawn twice), marked;
//            suspects: the marked file; every mesh baked into one world-space mesh with no vertex
//            moved; that + a random similarity; + a relabelling (reorder: vertices, faces, face
//            rotations); + noise of 0.05 % of the bbox side; the unmarked original.
//   scene30  30 meshes (OpenSubdiv cages refined to 1-2 levels, the Duck, the truck's meshes,
//            six small bolts) placed by random similarities, about 100k triangles, marked;
//            suspects: the marked file; merged into 6 and into 1 mesh; merged + relabelled;
//            merged + moved + noised (0.01 % of the scene's side); the unmarked original; the
//            marked 30 meshes among 70 unrelated ones (100 meshes); 100 unrelated meshes; 115
//            unrelated meshes of ~110k triangles.
//   engine   scene30's meshes at sizes over two orders of magnitude (x0.1 to x3), marked;
//            suspects: the marked file; joined by material into 4 meshes (gltf-transform join);
//            joined, quantised to 14 / 12 bits per axis and relabelled (what gltfpack -c and
//            -vp 12 do to the vertices); the unmarked original, as it is and joined + quantised.
// Writes OUT/scene.csv (OUT/scene_ONLY.csv with --only; one row per suspect: verdict, cages
// detected, bits, wall and CPU time, load) and prints it.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <thread>

#include "attacks/tessellate.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"
#include "scene_fixtures.h"

using namespace cagemark;
using namespace cagemark::bench;
namespace fs = std::filesystem;

namespace {

struct Args {
  std::string out = "results/scene", work, only;
  int jobs = 2, repeat = 3;
};

struct Row {
  std::string asset, suspect;
  std::size_t meshes = 0, triangles = 0;
  VerifyReport report;
  double median_s = 0;  ///< wall clock
  double median_cpu_s =
      0;            ///< process CPU time (user + system, all threads): the machine is shared
  double load = 0;  ///< 1-minute load average after the runs
};

double load1() {
  std::ifstream f("/proc/loadavg");
  double l = 0;
  f >> l;
  return l;
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

Bytes bench_key() {
  const std::string k = "bench-scene-key-0123456789abcdef";
  return Bytes(k.begin(), k.end());
}

std::string embed(const std::string& in, const std::string& out) {
  EmbedOptions e;
  e.input = in;
  e.output = out;
  e.key = bench_key();
  e.message = parse_message("hex:c0ffee42", 32);
  e.distortion = false;
  e.self_check = false;
  const EmbedReport r = embed_file(e);
  return r.record;
}

Row run(const std::string& asset, const std::string& name, const std::string& suspect,
        const std::string& record, const Args& a) {
  Row row;
  row.asset = asset;
  row.suspect = name;
  {
    std::unique_ptr<Asset> s = read_asset(suspect);
    row.meshes = s->meshes.size();
    for (const AssetMesh& m : s->meshes) row.triangles += triangles(m.cage.topology);
  }
  VerifyOptions o;
  o.suspect = suspect;
  o.record = record;
  o.key = bench_key();
  o.jobs = a.jobs;
  std::vector<double> times, cpu;
  for (int r = 0; r < a.repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_seconds();
    row.report = verify_file(o);
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    cpu.push_back(cpu_seconds() - c0);
  }
  std::sort(times.begin(), times.end());
  std::sort(cpu.begin(), cpu.end());
  row.median_s = times[times.size() / 2];
  row.median_cpu_s = cpu[cpu.size() / 2];
  row.load = load1();
  return row;
}

std::string summary(const VerifyReport& r, std::size_t& detected, std::size_t& full,
                    std::size_t& min_bits) {
  std::map<std::string, int> how;
  detected = full = 0;
  min_bits = 64;
  std::string budget;
  for (const CageVerdict& c : r.cages) {
    if (c.detected) ++detected;
    if (c.extraction.bits_matched == c.extraction.bits_total) ++full;
    min_bits = std::min(min_bits, c.extraction.bits_matched);
    ++how[c.correspondence + (c.scene.is_null() ? "" : "/scene")];
    if (!c.budget.empty())
      budget =
          "; budget ended on " +
          std::to_string(std::count_if(r.cages.begin(), r.cages.end(),
                                       [](const CageVerdict& v) { return !v.budget.empty(); })) +
          " cages";
  }
  std::string s;
  for (const auto& [k, n] : how) s += (s.empty() ? "" : " ") + k + ":" + std::to_string(n);
  return s + budget;
}

Similarity random_pose(DetRng& rng, double spread) {
  Similarity s = random_similarity(rng, 1.0);
  s.s = 1.0;
  s.t *= spread;
  return s;
}

/// The 30-mesh scene: cages, refined to reach ~100k triangles in all, placed apart.
std::vector<Cage> scene30(const std::string& data, DetRng& rng) {
  struct Slot {
    const char* path;
    int level;
    int copies;
  };
  const std::vector<Slot> slots = {{"opensubdiv/catmark_pawn.obj", 1, 3},
                                   {"opensubdiv/catmark_rook.obj", 1, 3},
                                   {"opensubdiv/catmark_bishop.obj", 1, 2},
                                   {"opensubdiv/catmark_car.obj", 1, 1},
                                   {"opensubdiv/catmark_helmet.obj", 2, 2},
                                   {"opensubdiv/catmark_torus.obj", 2, 2},
                                   {"opensubdiv/catmark_xord_interior.obj", 1, 1},
                                   {"opensubdiv/catmark_tent.obj", 2, 1},
                                   {"opensubdiv/catmark_pyramid.obj", 2, 1},
                                   {"opensubdiv/catmark_righthanded.obj", 1, 1},
                                   {"opensubdiv/catmark_single_crease.obj", 2, 1},
                                   {"draco-testdata/KhronosSampleModels/Duck/glTF/Duck.gltf", 0, 2},
                                   {"opensubdiv/catmark_cube.obj", 0, 6}};
  std::vector<Cage> out;
  for (const Slot& s : slots) {
    Cage base = load_cage(data + "/" + s.path);
    if (s.level > 0) {
      base = subdivide_mesh(base, s.level);
      base.tags = SubdivTags{};
      base.tags.scheme = Scheme::CatmullClark;
    }
    // Bring every piece to about unit size before placing it; bolts small.
    const double side = bounding_box(base.positions).largest_side();
    const double size = std::string(s.path).find("cube") != std::string::npos ? 0.08 : 1.0;
    for (int k = 0; k < s.copies; ++k) {
      Cage c = base;
      c.positions = (base.positions.rowwise() - bounding_box(base.positions).center().transpose()) *
                    (size / side);
      c = moved(c, random_pose(rng, 6.0));
      c.name = fs::path(s.path).stem().string() + "_" + std::to_string(k);
      out.push_back(std::move(c));
    }
  }
  std::unique_ptr<Asset> truck =
      read_asset(data + "/draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf");
  for (const AssetMesh& m : truck->meshes) {
    Cage c = m.cage;
    c.positions = (c.positions.rowwise() - bounding_box(c.positions).center().transpose()) /
                  bounding_box(c.positions).largest_side();
    out.push_back(moved(c, random_pose(rng, 6.0)));
  }
  return out;
}

/// Meshes no record holds: other cages refined, deformed off their shape, placed.
std::vector<Cage> unrelated(const std::string& data, std::size_t count,
                            std::size_t target_triangles, DetRng& rng) {
  const char* names[] = {"loop_icos_semisharp", "catmark_cubes_semisharp", "catmark_toroidal_tet",
                         "catmark_edgenone",    "catmark_gregory_test8",   "catmark_hole_test2",
                         "loop_cube",           "catmark_dart_edgecorner"};
  std::vector<Cage> bases;
  for (const char* n : names) {
    Cage c = load_cage(data + "/opensubdiv/" + std::string(n) + ".obj");
    bases.push_back(c);
  }
  std::vector<Cage> out;
  const std::size_t per = std::max<std::size_t>(12, target_triangles / count);
  for (std::size_t i = 0; i < count; ++i) {
    Cage c = bases[i % bases.size()];
    for (int l = 1; l <= 4 && triangles(c.topology) * 4 <= per * 2; ++l) {
      c = subdivide_mesh(bases[i % bases.size()], l);
    }
    c.tags = SubdivTags{};
    // A non-rigid bend so that no two are the same shape.
    const BoundingBox b = bounding_box(c.positions);
    const double side = b.largest_side(), bend = rng.uniform(-0.4, 0.4);
    for (Eigen::Index v = 0; v < c.positions.rows(); ++v) {
      Eigen::Vector3d x = (c.positions.row(v).transpose() - b.center()) / side;
      x.z() += bend * x.x() * x.x();
      c.positions.row(v) = x.transpose();
    }
    c.name = "unrelated_" + std::to_string(i);
    out.push_back(moved(c, random_pose(rng, 8.0)));
  }
  return out;
}

Cage shuffled(const Cage& c, DetRng& rng) {
  const Reordered r = reorder(c.topology, c.positions, rng);
  Cage out = c;
  out.topology = r.topology;
  out.positions = r.positions;
  return out;
}

/// The engine: scene30's meshes each rescaled about its centre by a log-uniform factor in
/// [0.1, 3] (bolts to engine blocks: sizes over two orders of magnitude, as a game asset's parts).
std::vector<Cage> engine_scene(const std::string& data, DetRng& rng) {
  std::vector<Cage> out = scene30(data, rng);
  for (Cage& c : out) {
    const Eigen::RowVector3d centre = bounding_box(c.positions).center().transpose();
    const double f = std::exp(rng.uniform(std::log(0.1), std::log(3.0)));
    c.positions = ((c.positions.rowwise() - centre) * f).rowwise() + centre;
  }
  return out;
}

/// What gltfpack -c does to the vertices of a scene: the meshes joined by material (`materials`
/// interleaved groups: parts of one material lie all over the scene), each joined mesh's
/// positions quantised to `bits` per axis (KHR_mesh_quantization, meshopt's default 14) and its
/// vertices and faces put in a new order (vertex-cache optimisation: a relabelling).
std::vector<Cage> joined_quantised(const std::vector<Cage>& meshes, std::size_t materials, int bits,
                                   bool relabel, DetRng& rng) {
  std::vector<std::vector<Cage>> groups(materials);
  for (std::size_t i = 0; i < meshes.size(); ++i) groups[i % materials].push_back(meshes[i]);
  std::vector<Cage> out;
  for (const std::vector<Cage>& g : groups) {
    Cage m = merge(g, "material " + std::to_string(out.size()));
    if (bits > 0) m.positions = quantize(m.positions, bits);
    if (relabel) m = shuffled(m, rng);
    out.push_back(std::move(m));
  }
  return out;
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
    else if (k == "--repeat")
      a.repeat = std::stoi(v);
    else if (k == "--only")
      a.only = v;
    else {
      std::cerr << "unknown option " << k << "\n";
      return 2;
    }
  }
  if (a.work.empty()) a.work = (fs::temp_directory_path() / "cagemark_bench_scene").string();
  fs::create_directories(a.work);
  fs::create_directories(a.out);
  const std::string data = CAGEMARK_TEST_DATA, w = a.work;
  std::vector<Row> rows;
  auto report = [&](const Row& r) {
    std::size_t det, full, minb;
    const std::string how = summary(r.report, det, full, minb);
    std::cerr << r.asset << " / " << r.suspect << ": "
              << (r.report.detected ? "DETECTED" : "not detected") << ", " << det << "/"
              << r.report.cages.size() << " cages detected, min bits " << minb << ", " << r.median_s
              << " s wall, " << r.median_cpu_s << " s CPU (" << how << ")\n";
    rows.push_back(r);
  };

  if (a.only.empty() || a.only == "truck") {
    const std::string in = data + "/draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf";
    const std::string marked = w + "/truck/marked.gltf";
    fs::create_directories(w + "/truck");
    const std::string record = embed(in, marked);
    std::unique_ptr<Asset> m = read_asset(marked);
    const Cage baked = merge(placed_meshes(*m), "baked");
    DetRng rng(28);
    write_scene({baked}, w + "/truck/baked.glb");
    write_scene(
        {moved(baked, random_similarity(rng, bounding_box(baked.positions).largest_side()))},
        w + "/truck/baked_similarity.glb");
    write_scene({shuffled(baked, rng)}, w + "/truck/baked_shuffle.glb");
    Cage noised = baked;
    noised.positions = noise_symmetric(baked.positions, 0.0005, rng);
    write_scene({noised}, w + "/truck/baked_noise.glb");
    report(run("truck", "marked copy", marked, record, a));
    for (const char* s : {"baked", "baked_similarity", "baked_shuffle", "baked_noise"})
      report(run("truck", s, w + "/truck/" + s + ".glb", record, a));
    report(run("truck", "unmarked original", in, record, a));
  }
  if (a.only.empty() || a.only == "scene30") {
    DetRng rng(30);
    const std::vector<Cage> scene = scene30(data, rng);
    const std::string original = w + "/s30/original.glb", marked = w + "/s30/marked.glb";
    write_scene(scene, original);
    const auto t0 = std::chrono::steady_clock::now();
    const std::string record = embed(original, marked);
    std::cerr << "scene30: " << scene.size() << " meshes embedded in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
              << " s\n";
    std::unique_ptr<Asset> m = read_asset(marked);
    const std::vector<Cage> mc = placed_meshes(*m);
    write_scene(merge_groups(mc, 5), w + "/s30/merged6.glb");
    const Cage one = merge(mc, "merged");
    write_scene({one}, w + "/s30/merged1.glb");
    write_scene({shuffled(one, rng)}, w + "/s30/merged1_shuffle.glb");
    // Noise of 0.01 % of the whole scene's side: ~0.1 % of each object's, as 0.05 % of one asset's.
    Cage mn = moved(one, random_similarity(rng, 10.0));
    mn.positions = noise_symmetric(mn.positions, 0.0001, rng);
    write_scene({mn}, w + "/s30/merged1_moved_noise.glb");
    std::vector<Cage> decoys = mc;
    for (Cage& c : unrelated(data, 70, 60000, rng)) decoys.push_back(std::move(c));
    write_scene(decoys, w + "/s30/decoys100.glb");
    write_scene(unrelated(data, 100, 100000, rng), w + "/s30/unrelated100.glb");
    write_scene(unrelated(data, 115, 110000, rng), w + "/s30/unrelated115.glb");
    report(run("scene30", "marked copy", marked, record, a));
    for (const char* s : {"merged6", "merged1", "merged1_shuffle", "merged1_moved_noise"})
      report(run("scene30", s, w + "/s30/" + s + ".glb", record, a));
    report(run("scene30", "unmarked original", original, record, a));
    for (const char* s : {"decoys100", "unrelated100", "unrelated115"})
      report(run("scene30", s, w + "/s30/" + s + ".glb", record, a));
  }

  if (a.only.empty() || a.only == "engine") {
    DetRng rng(29);
    const std::vector<Cage> scene = engine_scene(data, rng);
    const std::string original = w + "/engine/original.glb", marked = w + "/engine/marked.glb";
    write_scene(scene, original);
    const std::string record = embed(original, marked);
    const std::vector<Cage> mc = placed_meshes(*read_asset(marked));
    write_scene(joined_quantised(mc, 4, 0, false, rng), w + "/engine/joined.glb");
    write_scene(joined_quantised(mc, 4, 14, true, rng), w + "/engine/meshopt14.glb");
    write_scene(joined_quantised(mc, 4, 12, true, rng), w + "/engine/meshopt12.glb");
    write_scene(joined_quantised(scene, 4, 14, true, rng), w + "/engine/original_meshopt14.glb");
    report(run("engine", "marked copy", marked, record, a));
    report(run("engine", "joined by material", w + "/engine/joined.glb", record, a));
    report(run("engine", "joined + 14-bit + reordered", w + "/engine/meshopt14.glb", record, a));
    report(run("engine", "joined + 12-bit + reordered", w + "/engine/meshopt12.glb", record, a));
    report(run("engine", "unmarked original", original, record, a));
    report(run("engine", "unmarked joined + 14-bit + reordered",
               w + "/engine/original_meshopt14.glb", record, a));
  }

  const std::string csv_path = a.out + "/scene" + (a.only.empty() ? "" : "_" + a.only) + ".csv";
  std::ofstream csv(csv_path);
  csv << "asset,suspect,meshes,triangles,detected,cages_detected,cages,cages_all_bits,min_bits,"
         "median_s,median_cpu_s,load1,correspondences\n";
  for (const Row& r : rows) {
    std::size_t det, full, minb;
    const std::string how = summary(r.report, det, full, minb);
    csv << r.asset << "," << r.suspect << "," << r.meshes << "," << r.triangles << ","
        << (r.report.detected ? 1 : 0) << "," << det << "," << r.report.cages.size() << "," << full
        << "," << minb << "," << r.median_s << "," << r.median_cpu_s << "," << r.load << ",\""
        << how << "\"\n";
  }
  std::cerr << "wrote " << csv_path << " (" << std::thread::hardware_concurrency()
            << " cores, jobs " << a.jobs << ", median of " << a.repeat << ")\n";
  return 0;
}
