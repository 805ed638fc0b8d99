// A minimal glTF 2.0 binary writer for the report's heat-map copies: one buffer, one mesh, one
// triangle primitive. Layout rules followed (glTF 2.0 spec, "GLB File Format Specification" and
// "Accessor Data Alignment"): 12-byte header, a JSON chunk padded with spaces and a BIN chunk
// padded with zeros to 4 bytes, every bufferView offset a multiple of 4, POSITION with min/max.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "bulk/evidence.h"
#include "core/version.h"

namespace cagemark {

namespace {

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

template <class T>
void append(std::string& bin, const std::vector<T>& v) {
  const std::size_t at = bin.size();
  bin.resize(at + v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(&bin[at], v.data(), v.size() * sizeof(T));
  while (bin.size() % 4) bin.push_back('\0');
}

/// sRGB byte → linear (COLOR_0 is linear in glTF).
float linear(std::uint8_t c) {
  const double s = c / 255.0;
  return static_cast<float>(s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4));
}

}  // namespace

std::string heatmap_glb(const DistanceField& f, const std::string& name) {
  const std::size_t n = static_cast<std::size_t>(f.positions.rows());
  const double vmax = f.p95 > 0 ? f.p95 : (f.max > 0 ? f.max : 1);
  std::vector<float> pos(3 * n), col(3 * n), dist(n);
  std::vector<std::uint32_t> idx;
  float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = heat_colour(f.distance[i] / vmax);
    for (int k = 0; k < 3; ++k) {
      const float p = static_cast<float>(f.positions(static_cast<Eigen::Index>(i), k));
      pos[3 * i + k] = p;
      lo[k] = std::min(lo[k], p);
      hi[k] = std::max(hi[k], p);
      col[3 * i + k] = linear(c[static_cast<std::size_t>(k)]);
    }
    dist[i] = static_cast<float>(f.distance[i]);
  }
  for (const auto& t : f.triangles) idx.insert(idx.end(), t.begin(), t.end());

  std::string bin;
  nlohmann::json views = nlohmann::json::array();
  auto view = [&](const auto& data, int target) {
    const std::size_t offset = bin.size();
    append(bin, data);
    views.push_back({{"buffer", 0},
                     {"byteOffset", offset},
                     {"byteLength", data.size() * sizeof(data[0])},
                     {"target", target}});
    return views.size() - 1;
  };
  const std::size_t vp = view(pos, 34962), vc = view(col, 34962), vd = view(dist, 34962),
                    vi = view(idx, 34963);
  nlohmann::json j;
  j["asset"] = {{"version", "2.0"}, {"generator", std::string("cagemark ") + tool_version()}};
  j["scene"] = 0;
  j["scenes"] = {{{"nodes", {0}}}};
  j["nodes"] = {{{"mesh", 0}, {"name", name}}};
  j["materials"] = {
      {{"name", "distance"},
       {"doubleSided", true},
       {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 0.9}}}}};
  nlohmann::json prim;
  prim["attributes"] = {{"POSITION", 0}, {"COLOR_0", 1}, {"_DISTANCE", 2}};
  prim["indices"] = 3;
  prim["material"] = 0;
  prim["mode"] = 4;  // triangles
  nlohmann::json mesh;
  mesh["name"] = name;
  mesh["primitives"] = nlohmann::json::array({prim});
  j["meshes"] = nlohmann::json::array({mesh});
  j["accessors"] = {
      {{"bufferView", vp},
       {"componentType", 5126},
       {"count", n},
       {"type", "VEC3"},
       {"min", {lo[0], lo[1], lo[2]}},
       {"max", {hi[0], hi[1], hi[2]}}},
      {{"bufferView", vc}, {"componentType", 5126}, {"count", n}, {"type", "VEC3"}},
      {{"bufferView", vd}, {"componentType", 5126}, {"count", n}, {"type", "SCALAR"}},
      {{"bufferView", vi}, {"componentType", 5125}, {"count", idx.size()}, {"type", "SCALAR"}}};
  j["bufferViews"] = views;
  j["buffers"] = {{{"byteLength", bin.size()}}};
  j["extras"] = {{"distance_units", "fraction of the reference bounding box's largest side"},
                 {"colour_scale_max", vmax},
                 {"subdivision_level", f.level}};
  std::string text = j.dump();
  while (text.size() % 4) text.push_back(' ');

  std::string out;
  put_u32(out, 0x46546C67);  // "glTF"
  put_u32(out, 2);
  put_u32(out, static_cast<std::uint32_t>(12 + 8 + text.size() + 8 + bin.size()));
  put_u32(out, static_cast<std::uint32_t>(text.size()));
  put_u32(out, 0x4E4F534A);  // "JSON"
  out += text;
  put_u32(out, static_cast<std::uint32_t>(bin.size()));
  put_u32(out, 0x004E4942);  // "BIN\0"
  out += bin;
  return out;
}

}  // namespace cagemark
