#include "pipeline/compare.h"

#include <memory>

#include "core/error.h"
#include "formats/asset.h"

namespace cagemark {

namespace {

CageDistortion compare_cages(const AssetMesh& a, const AssetMesh& b, int level) {
  CageDistortion r;
  r.label = a.label;
  if (a.cage.topology == b.cage.topology) {
    r.distortion = surface_distortion(a.cage, b.cage.positions, level);
    r.method = "limit surfaces (subdivision level " + std::to_string(level) + ")";
  } else {
    r.distortion =
        mesh_distance(b.cage.topology, b.cage.positions, a.cage.topology, a.cage.positions);
    r.method = "vertices of B to the surface of A (different topologies)";
  }
  return r;
}

nlohmann::json pair_json(const CageDistortion& c) {
  const Distortion& d = c.distortion;
  return {{"l1", d.l1},       {"l2", d.l2},           {"linf", d.linf},
          {"level", d.level}, {"samples", d.samples}, {"method", c.method}};
}

}  // namespace

nlohmann::json DistortionReport::to_json() const {
  nlohmann::json j = cages.empty() ? nlohmann::json::object() : pair_json(cages.front());
  if (cages.size() > 1) {
    j["cages"] = nlohmann::json::array();
    for (const CageDistortion& c : cages) {
      nlohmann::json e = pair_json(c);
      e["label"] = c.label;
      j["cages"].push_back(std::move(e));
    }
  }
  return j;
}

DistortionReport distortion_between(const std::string& a, const std::string& b, int level) {
  const std::unique_ptr<Asset> da = read_asset(a), db = read_asset(b);
  if (da->meshes.size() != db->meshes.size())
    throw UsageError("'" + a + "' holds " + std::to_string(da->meshes.size()) + " cage(s) and '" +
                     b + "' " + std::to_string(db->meshes.size()) +
                     "; distortion compares them mesh by mesh");
  DistortionReport r;
  r.a = a;
  r.b = b;
  for (std::size_t i = 0; i < da->meshes.size(); ++i)
    r.cages.push_back(compare_cages(da->meshes[i], db->meshes[i], level));
  return r;
}

}  // namespace cagemark
