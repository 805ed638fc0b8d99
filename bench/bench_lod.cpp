// How far down a level of detail still carries the mark: each marked asset simplified to a
// share of its vertices by three simplifiers, verified (lod/resample.h does the work), the bits
// per cage written as a table.
//
//   bench_lod [--out results/lod] [--work DIR] [--jobs 2] [--ratios 0.9,0.75,0.5,0.25]
//
// Simplifiers (every mesh of the asset on its own):
//   meshopt   meshoptimizer's meshopt_simplify (what `gltf-transform simplify` and gltfpack -si
//             run), no error bound, target = ratio x the index count; collapses keep vertex
//             positions (float, as a glTF stores them);
//   quadric   OpenMesh's quadric decimater (halfedge collapses: survivors keep their positions),
//             target = ratio x the vertex count;
//   placed    the same with every kept vertex moved to its quadric optimum (Blender-style
//             decimation; no vertex stays where it was).
// Assets: the Duck and the two-mesh Cesium Milk Truck (glTF), the OpenSubdiv pawn, rook and
// bishop cages (OBJ). Writes OUT/lod.csv: asset, simplifier, ratio asked, vertex ratio got,
// bits per cage, detected; OUT/lod_unmarked.csv the same for the unmarked original simplified
// the same way (must never be detected).
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <tuple>

#include "attacks/tessellate.h"
#include "core/error.h"
#include "lod_fixtures.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"
#include "scene_fixtures.h"

using namespace cagemark;
using namespace cagemark::bench;
namespace fs = std::filesystem;

namespace {

Bytes bench_key() {
  const std::string k = "bench-lod-key-0123456789abcdef!!";
  return Bytes(k.begin(), k.end());
}

Cage simplified(const Cage& mesh, const std::string& how, double ratio) {
  if (how == "meshopt") return meshopt_simplified(mesh, ratio);
  const auto target = std::max<std::size_t>(
      4, static_cast<std::size_t>(ratio * static_cast<double>(mesh.num_vertices())));
  return how == "quadric" ? simplify_mesh(mesh, target) : simplify_mesh_placed(mesh, target);
}

std::string fmt(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

/// Every mesh of `m` simplified, written to `suspect`, verified: "vertex_ratio,bits,detected,
/// correspondence,seconds" (bits per recorded cage).
std::string run_case(const Asset& m, const std::string& how, double ratio,
                     const std::string& suspect, const std::string& record, int jobs) {
  std::vector<Cage> lods;
  std::size_t before = 0, after = 0;
  for (const AssetMesh& am : m.meshes) {
    Cage c = am.cage;
    resolve_default_scheme(c);
    lods.push_back(simplified(c, how, ratio));
    before += c.num_vertices();
    after += lods.back().num_vertices();
  }
  const std::string vr = fmt(static_cast<double>(after) / static_cast<double>(before));
  VerifyReport r;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    write_scene(lods, suspect);
    VerifyOptions o;
    o.suspect = suspect;
    o.record = record;
    o.key = bench_key();
    o.jobs = jobs;
    r = verify_file(o);
  } catch (const Error& err) {
    // A simplifier may leave an edge shared by three faces: no cage, so no verify.
    return vr + ",unreadable,0,\"" + err.what() + "\",0";
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::string bits, corr;
  for (const CageVerdict& c : r.cages) {
    bits += (bits.empty() ? "" : " ") + std::to_string(c.extraction.bits_matched) + "/" +
            std::to_string(c.extraction.bits_total);
    corr += (corr.empty() ? "" : " ") + c.correspondence;
  }
  return vr + "," + bits + "," + (r.detected ? "1" : "0") + "," + corr + "," + fmt(secs);
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir = "results/lod", work;
  int jobs = 2;
  std::vector<double> ratios = {0.9, 0.75, 0.5, 0.25};
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--out")
      out_dir = v;
    else if (k == "--work")
      work = v;
    else if (k == "--jobs")
      jobs = std::stoi(v);
    else if (k == "--ratios") {
      ratios.clear();
      std::stringstream ss(v);
      for (std::string t; std::getline(ss, t, ',');) ratios.push_back(std::stod(t));
    } else {
      std::cerr << "unknown option " << k << "\n";
      return 2;
    }
  }
  if (work.empty()) work = (fs::temp_directory_path() / "cagemark_bench_lod").string();
  fs::create_directories(work);
  fs::create_directories(out_dir);
  const std::string data = CAGEMARK_TEST_DATA;
  const std::vector<std::pair<std::string, std::string>> assets = {
      {"Duck", data + "/draco-testdata/KhronosSampleModels/Duck/glTF/Duck.gltf"},
      {"CesiumMilkTruck", data + "/draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf"},
      {"pawn", data + "/opensubdiv/catmark_pawn.obj"},
      {"rook", data + "/opensubdiv/catmark_rook.obj"},
      {"bishop", data + "/opensubdiv/catmark_bishop.obj"}};
  // The unmarked original simplified the same way must never be detected: lod_unmarked.csv.
  std::ofstream csv(out_dir + "/lod.csv"), unmarked_csv(out_dir + "/lod_unmarked.csv");
  for (std::ofstream* f : {&csv, &unmarked_csv})
    *f << "asset,simplifier,ratio,vertex_ratio,bits,detected,correspondence,seconds\n";
  for (const auto& [name, path] : assets) {
    const std::string marked = work + "/" + name + "_marked" + fs::path(path).extension().string();
    EmbedOptions e;
    e.input = path;
    e.output = marked;
    e.key = bench_key();
    e.message = parse_message("hex:1a2b3c4d", 32);
    e.distortion = false;
    e.self_check = false;
    const std::string record = embed_file(e).record;
    const std::tuple<const char*, std::string, std::ofstream*> copies[] = {
        {"marked", marked, &csv}, {"unmarked", path, &unmarked_csv}};
    for (const auto& [copy, file, out] : copies) {
      std::unique_ptr<Asset> m = read_asset(file);
      for (const char* how : {"meshopt", "quadric", "placed"})
        for (double ratio : ratios) {
          const std::string row = name + "," + how + "," + fmt(ratio);
          const std::string suspect =
              work + "/" + name + "_" + copy + "_" + how + "_" + std::to_string(ratio) + ".glb";
          const std::string result = run_case(*m, how, ratio, suspect, record, jobs);
          *out << row << "," << result << "\n";
          out->flush();
          std::cerr << copy << " " << row << ": " << result << "\n";
        }
    }
  }
  return 0;
}
