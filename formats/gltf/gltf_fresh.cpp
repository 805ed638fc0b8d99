// A fresh glTF from cages (for `convert` and format changes). glTF has no polygons, so each
// face is fanned and FB_ngon_encoding marks the primitive; the fan anchor of a polygon is
// chosen to differ from the previous polygon's anchor, because the decoder joins consecutive
// triangles that share their first index (the pitfall assimp hit, see asset-conventions.md).
#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "core/version.h"
#include "formats/gltf/gltf.h"
#include "formats/gltf/gltf_accessor.h"
#include "formats/gltf/gltf_asset.h"

namespace cagemark::detail {

namespace {

using gltf::Json;

void append(std::string& buf, const std::string& bytes) {
  while (buf.size() % 4) buf.push_back('\0');
  buf += bytes;
}

}  // namespace

std::vector<WrittenFile> serialize_gltf(const std::vector<Cage>& cages, bool binary,
                                        const std::string& output) {
  (void)binary;  // the container follows the output's extension
  Json j = Json::object();
  j["asset"] = {{"version", "2.0"}, {"generator", std::string("cagemark ") + tool_version()}};
  j["scene"] = 0;
  j["scenes"] = Json::array({Json{{"nodes", Json::array()}}});
  j["nodes"] = Json::array();
  j["meshes"] = Json::array();
  j["accessors"] = Json::array();
  j["bufferViews"] = Json::array();
  std::string buf;
  bool any_ngon = false;
  for (std::size_t i = 0; i < cages.size(); ++i) {
    const Cage& c = cages[i];
    std::vector<double> pos(static_cast<std::size_t>(c.positions.size()));
    for (Eigen::Index v = 0; v < c.positions.rows(); ++v)
      for (int k = 0; k < 3; ++k)
        pos[static_cast<std::size_t>(3 * v + k)] = static_cast<float>(c.positions(v, k));
    std::vector<double> idx;
    bool ngon = false;
    std::uint32_t prev_anchor = 0xffffffffu;
    std::size_t off = 0;
    for (std::uint32_t n : c.topology.face_sizes) {
      const std::uint32_t* f = c.topology.face_vertices.data() + off;
      off += n;
      ngon = ngon || n > 3;
      const std::uint32_t a = f[0] == prev_anchor ? 1 : 0;
      for (std::uint32_t t = 0; t + 2 < n; ++t)
        for (std::uint32_t k : {a, (a + t + 1) % n, (a + t + 2) % n}) idx.push_back(f[k]);
      prev_anchor = f[a];
    }
    any_ngon = any_ngon || ngon;
    const std::size_t pv = j["bufferViews"].size();
    append(buf, gltf::pack(pos, TINYGLTF_COMPONENT_TYPE_FLOAT));
    j["bufferViews"].push_back({{"buffer", 0},
                                {"byteOffset", buf.size() - pos.size() * 4},
                                {"byteLength", pos.size() * 4},
                                {"target", 34962}});
    append(buf, gltf::pack(idx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT));
    j["bufferViews"].push_back({{"buffer", 0},
                                {"byteOffset", buf.size() - idx.size() * 4},
                                {"byteLength", idx.size() * 4},
                                {"target", 34963}});
    Json mn = Json::array(), mx = Json::array();
    for (int k = 0; k < 3; ++k) {
      double lo = pos.empty() ? 0 : pos[static_cast<std::size_t>(k)], hi = lo;
      for (std::size_t q = static_cast<std::size_t>(k); q < pos.size(); q += 3)
        lo = std::min(lo, pos[q]), hi = std::max(hi, pos[q]);
      mn.push_back(lo);
      mx.push_back(hi);
    }
    const std::size_t pa = j["accessors"].size();
    j["accessors"].push_back({{"bufferView", pv},
                              {"componentType", TINYGLTF_COMPONENT_TYPE_FLOAT},
                              {"count", c.positions.rows()},
                              {"type", "VEC3"},
                              {"min", mn},
                              {"max", mx}});
    j["accessors"].push_back({{"bufferView", pv + 1},
                              {"componentType", TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
                              {"count", idx.size()},
                              {"type", "SCALAR"}});
    Json prim = {{"attributes", {{"POSITION", pa}}}, {"indices", pa + 1}, {"mode", 4}};
    if (ngon) prim["extensions"] = {{"FB_ngon_encoding", Json::object()}};
    Json mesh = {{"primitives", Json::array({prim})}};
    if (!c.name.empty()) mesh["name"] = c.name;
    j["meshes"].push_back(std::move(mesh));
    Json node = {{"mesh", i}};
    if (!c.name.empty()) node["name"] = c.name;
    j["nodes"].push_back(std::move(node));
    j["scenes"][0]["nodes"].push_back(i);
  }
  if (any_ngon) j["extensionsUsed"] = Json::array({"FB_ngon_encoding"});
  j["buffers"] = Json::array({Json{{"byteLength", buf.size()}}});
  gltf::Document none;
  return gltf::write_container(none, std::move(j), {buf}, {true}, output);
}

}  // namespace cagemark::detail
