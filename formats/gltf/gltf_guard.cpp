// The guard in front of tinygltf (see gltf_guard.h for what and why). Everything here works on
// our own ordered parse of the JSON, so that tinygltf only ever sees a document whose indices,
// ranges, URIs and sizes were checked; its unchecked Draco path is the main reason.
#include "formats/gltf/gltf_guard.h"

#include <algorithm>
#include <cctype>
#include <climits>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>

#include "core/error.h"
#include "core/limits.h"
#include "formats/draco/draco_codec.h"
#include "json/bounded_json.h"

namespace cagemark::gltf {

namespace fs = std::filesystem;

namespace {

std::string canonical_path(const fs::path& p) {
  std::error_code ec;
  const fs::path a = fs::absolute(p, ec);
  if (ec) return "";
  const fs::path c = fs::weakly_canonical(a, ec);
  return ec ? "" : c.lexically_normal().string();
}

/// True when `p` (canonical) is strictly inside `folder` (canonical).
bool inside(const std::string& folder, const std::string& p) {
  if (folder.empty() || p.empty()) return false;
  const fs::path rel = fs::path(p).lexically_relative(folder);
  if (rel.empty() || rel.is_absolute() || rel == ".") return false;
  for (const auto& part : rel)
    if (part == "..") return false;
  return true;
}

ConfinedFs* self(void* user) { return static_cast<ConfinedFs*>(user); }

bool cb_exists(const std::string& path, void* user) { return self(user)->allowed(path); }
std::string cb_expand(const std::string& path, void*) { return path; }  // no ~ or $VAR expansion
bool cb_read(std::vector<unsigned char>* out, std::string* err, const std::string& path,
             void* user) {
  std::string why;
  const std::vector<unsigned char>* bytes = self(user)->read(path, &why);
  if (!bytes) {
    if (err) *err += why;
    return false;
  }
  *out = *bytes;
  return true;
}
bool cb_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "cagemark never lets tinygltf write files";
  return false;
}

bool is_int(const Json& j) { return j.is_number_integer() || j.is_number_unsigned(); }

/// j[key] as a non-negative integer, or nullopt when absent or of another type.
std::optional<std::uint64_t> uint_field(const Json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) return std::nullopt;
  const Json& v = j[key];
  if (v.is_number_unsigned()) return v.get<std::uint64_t>();
  if (v.is_number_integer() && v.get<std::int64_t>() >= 0)
    return static_cast<std::uint64_t>(v.get<std::int64_t>());
  return std::nullopt;
}

const Json& array_or_empty(const Json& j, const char* key) {
  static const Json empty = Json::array();
  return j.is_object() && j.contains(key) && j[key].is_array() ? j[key] : empty;
}

/// Bytes per component of a glTF componentType; 0 when unknown (tinygltf would say -1).
std::size_t component_bytes(std::uint64_t t) {
  switch (t) {
    case 5120:
    case 5121:
      return 1;
    case 5122:
    case 5123:
      return 2;
    case 5125:
    case 5126:
      return 4;
    default:
      return 0;
  }
}

std::size_t type_components(const std::string& t) {
  if (t == "SCALAR") return 1;
  if (t == "VEC2") return 2;
  if (t == "VEC3") return 3;
  if (t == "VEC4" || t == "MAT2") return 4;
  if (t == "MAT3") return 9;
  if (t == "MAT4") return 16;
  return 0;
}

/// A URI's refusal reason, or "" when it is data: or a relative path inside the folder.
std::string uri_problem(const std::string& uri) {
  if (is_data_uri(uri)) return "";
  std::size_t i = 0;
  while (i < uri.size() && (std::isalnum(static_cast<unsigned char>(uri[i])) || uri[i] == '+' ||
                            uri[i] == '-' || uri[i] == '.'))
    ++i;
  if (i > 0 && i < uri.size() && uri[i] == ':' && std::isalpha(static_cast<unsigned char>(uri[0])))
    return "has the scheme '" + uri.substr(0, i) +
           ":'; only data: URIs and relative paths are read";
  const std::string path = uri_decode(uri);
  if (path.empty()) return "is empty";
  if (path.find('\0') != std::string::npos) return "contains a NUL byte";
  if (path.find('\\') != std::string::npos) return "contains a backslash; use '/' in glTF URIs";
  if (path[0] == '/') return "is an absolute path";
  if (path[0] == '~') return "starts with '~' (a home folder)";
  for (const auto& part : fs::path(path))
    if (part == "..") return "leaves the asset's folder through '..'";
  return "";
}

/// The GLB BIN chunk (empty when absent or malformed; tinygltf reports that).
std::string_view glb_bin_chunk(const std::string& glb) {
  auto le32 = [&](std::size_t o) {
    std::uint32_t v = 0;
    for (int k = 3; k >= 0; --k)
      v = (v << 8) | static_cast<unsigned char>(glb[o + static_cast<std::size_t>(k)]);
    return static_cast<std::size_t>(v);
  };
  if (glb.size() < 20) return {};
  const std::size_t json_end = 20 + le32(12);
  if (json_end > glb.size() || glb.size() - json_end < 8) return {};
  const std::size_t len = le32(json_end);
  if (glb.compare(json_end + 4, 4, std::string("BIN\0", 4)) != 0 || len > glb.size() - json_end - 8)
    return {};
  return std::string_view(glb).substr(json_end + 8, len);
}

/// Buffer b's bytes as tinygltf will load them, or nullopt when they cannot be had (then
/// tinygltf fails to load the buffer and never reaches its Draco code).
std::optional<std::string> buffer_bytes(const Json& json, std::size_t b, const std::string& glb,
                                        ConfinedFs& files, const std::string& folder) {
  const Json& buf = array_or_empty(json, "buffers")[b];
  const auto length = uint_field(buf, "byteLength");
  if (!length) return std::nullopt;
  const std::string uri =
      buf.contains("uri") && buf["uri"].is_string() ? buf["uri"].get<std::string>() : "";
  if (uri.empty()) {
    const std::string_view bin = glb.empty() || b != 0 ? std::string_view() : glb_bin_chunk(glb);
    if (bin.size() < *length) return std::nullopt;
    return std::string(bin.substr(0, static_cast<std::size_t>(*length)));
  }
  std::vector<unsigned char> data;
  if (is_data_uri(uri)) {
    std::string mime;
    if (!tinygltf::IsDataURI(uri) ||
        !tinygltf::DecodeDataURI(&data, mime, uri, static_cast<std::size_t>(*length), true))
      return std::nullopt;
  } else {
    std::string why;
    const auto* bytes = files.read((fs::path(folder) / uri_decode(uri)).string(), &why);
    if (!bytes || bytes->size() != *length) return std::nullopt;
    data = *bytes;
  }
  return std::string(data.begin(), data.end());
}

/// Checks of one KHR_draco_mesh_compression primitive (see gltf_guard.h item 3).
void check_draco_primitive(const Json& json, const Json& prim, const Json& ext,
                           const std::string& what, const std::string& glb, ConfinedFs& files,
                           const std::string& folder) {
  const Json& views = array_or_empty(json, "bufferViews");
  const Json& buffers = array_or_empty(json, "buffers");
  const Json& accessors = array_or_empty(json, "accessors");
  if (!ext.is_object() || !ext.contains("bufferView") || !is_int(ext["bufferView"]))
    return;  // tinygltf skips it
  const std::int64_t v = ext["bufferView"].get<std::int64_t>();
  if (v < 0 || static_cast<std::size_t>(v) >= views.size() ||
      !views[static_cast<std::size_t>(v)].is_object())
    throw InputError(what + ": its Draco extension names buffer view " + std::to_string(v) +
                     ", which does not exist");
  const Json& view = views[static_cast<std::size_t>(v)];
  const auto b = uint_field(view, "buffer");
  if (!b || *b >= buffers.size())
    throw InputError(what + ": Draco buffer view " + std::to_string(v) +
                     " names no existing buffer");
  const std::uint64_t offset = uint_field(view, "byteOffset").value_or(0);
  const auto length = uint_field(view, "byteLength");
  const auto buffer_length = uint_field(buffers[*b], "byteLength");
  if (!length || !buffer_length || offset > *buffer_length || *length > *buffer_length - offset)
    throw InputError(
        what + ": Draco buffer view " + std::to_string(v) +
        " does not lie within its buffer (byteOffset + byteLength > the buffer's byteLength)");
  const Json& attrs = prim.contains("attributes") && prim["attributes"].is_object()
                          ? prim["attributes"]
                          : Json::object();
  auto check_accessor = [&](std::int64_t a, const std::string& role, bool index) {
    if (a < 0 || static_cast<std::size_t>(a) >= accessors.size() ||
        !accessors[static_cast<std::size_t>(a)].is_object())
      throw InputError(what + ": " + role + " accessor " + std::to_string(a) + " does not exist");
    const auto ct = uint_field(accessors[static_cast<std::size_t>(a)], "componentType");
    const std::size_t size = ct ? component_bytes(*ct) : 0;
    if (size == 0 || (index && (*ct == 5120 || *ct == 5122 || *ct == 5126)))
      throw InputError(
          what + ": " + role + " accessor " + std::to_string(a) + " has no valid " +
          (index ? "index component type (UNSIGNED_BYTE, _SHORT or _INT)" : "component type"));
  };
  if (prim.contains("indices") && is_int(prim["indices"]))
    check_accessor(prim["indices"].get<std::int64_t>(), "index", true);
  std::vector<std::int64_t> ids;
  if (ext.contains("attributes") && ext["attributes"].is_object())
    for (const auto& [name, id] : ext["attributes"].items()) {
      if (!is_int(id) || !attrs.contains(name) || !is_int(attrs[name]))
        continue;  // tinygltf stops there
      check_accessor(attrs[name].get<std::int64_t>(), name, false);
      ids.push_back(id.get<std::int64_t>());
    }
  // Decode once (tinygltf will decode again): the ids it follows must exist, with 1..4 components.
  const auto bytes = buffer_bytes(json, static_cast<std::size_t>(*b), glb, files, folder);
  if (!bytes) return;
  const std::unique_ptr<draco::Mesh> mesh =
      detail::decode_draco_mesh(std::string_view(*bytes).substr(static_cast<std::size_t>(offset),
                                                                static_cast<std::size_t>(*length)),
                                what + "'s Draco stream");
  check_vertex_limit(what, mesh->num_points());
  check_face_index_limit(what, std::size_t(3) * mesh->num_faces());
  for (std::int64_t id : ids) {
    const draco::PointAttribute* pa =
        id < 0 || id > INT32_MAX ? nullptr
                                 : mesh->GetAttributeByUniqueId(static_cast<std::uint32_t>(id));
    if (!pa)
      throw InputError(what + ": its Draco extension names attribute id " + std::to_string(id) +
                       ", which the Draco stream does not have");
    if (pa->num_components() < 1 || pa->num_components() > 4)
      throw InputError(what + ": Draco attribute id " + std::to_string(id) + " has " +
                       std::to_string(pa->num_components()) +
                       " components; glTF attributes have 1 to 4");
  }
}

}  // namespace

ConfinedFs::ConfinedFs(const std::string& asset_path) {
  const fs::path dir = fs::path(asset_path).parent_path();
  folder_ = canonical_path(dir.empty() ? fs::path(".") : dir);
}

tinygltf::FsCallbacks ConfinedFs::callbacks() {
  tinygltf::FsCallbacks c{};
  c.FileExists = &cb_exists;
  c.ExpandFilePath = &cb_expand;
  c.ReadWholeFile = &cb_read;
  c.WriteWholeFile = &cb_write;
  c.user_data = this;
  return c;
}

bool ConfinedFs::allowed(const std::string& path) const {
  const std::string c = canonical_path(path);
  std::error_code ec;
  return inside(folder_, c) && fs::is_regular_file(c, ec);
}

const std::vector<unsigned char>* ConfinedFs::read(const std::string& path, std::string* why) {
  const std::string c = canonical_path(path);
  if (!inside(folder_, c)) {
    *why = "'" + path + "' is outside the asset's folder; cagemark reads no file there";
    return nullptr;
  }
  if (auto it = cache_.find(c); it != cache_.end()) return &it->second;
  std::error_code ec;
  if (!fs::is_regular_file(c, ec)) {
    *why = "'" + path + "' is not a regular file";
    return nullptr;
  }
  const std::uintmax_t size = fs::file_size(c, ec);
  const std::size_t max = std::min(limits().max_file_bytes, limits().max_buffer_bytes);
  if (ec || size > max) {
    *why = "'" + path + "' is " + std::to_string(size) + " bytes, over the limit of " +
           std::to_string(max) + " (raise it with --max-file-bytes / --max-buffer-bytes)";
    return nullptr;
  }
  std::vector<unsigned char> bytes(static_cast<std::size_t>(size));
  std::ifstream in(c, std::ios::binary);
  if (!in || (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()),
                                   static_cast<std::streamsize>(size)))) {
    *why = "'" + path + "' could not be read";
    return nullptr;
  }
  return &(cache_[c] = std::move(bytes));
}

Json parse_json_limited(const std::string& text, const std::string& where) {
  // One linear scan (json/bounded_json.h) before the document is built: nesting, the number of
  // values, and duplicate keys, which glTF 2.0 forbids ("names within JSON objects must be
  // unique") and which tinygltf and this guard could otherwise resolve differently.
  JsonScanOptions so;
  so.max_depth = limits().max_json_depth;
  so.max_values = limits().max_json_values;
  const JsonScan s = scan_json(text, so);
  if (s.refusal) {
    const JsonRefusal& r = *s.refusal;
    const std::string at = r.where.empty() ? "the root object" : "the object at " + r.where;
    switch (r.kind) {
      case JsonRefusal::Kind::Depth:
        check_json_depth_limit(where, r.count);
        break;
      case JsonRefusal::Kind::Values:
        check_json_values_limit(where, r.count);
        break;
      case JsonRefusal::Kind::DuplicateKey:
        throw InputError(where + ": " + at + " names the key \"" + r.detail.substr(0, 80) +
                         "\" twice; glTF 2.0 requires unique keys");
      case JsonRefusal::Kind::Syntax:
      case JsonRefusal::Kind::Canonical:
        break;
    }
    throw InputError(where + " is not valid glTF JSON: " + r.detail);
  }
  return Json::parse(text);  // linear: no callback
}

void check_before_tinygltf(const Json& json, const std::string& glb, ConfinedFs& files,
                           const std::string& path) {
  const std::string where = "'" + path + "'";
  const std::string folder = fs::path(path).parent_path().string();
  // Top-level collections are arrays (tinygltf silently skips anything else, and our own code
  // indexes them as arrays).
  for (const char* key : {"accessors", "animations", "buffers", "bufferViews", "cameras",
                          "extensionsRequired", "extensionsUsed", "images", "materials", "meshes",
                          "nodes", "samplers", "scenes", "skins", "textures"})
    if (json.contains(key) && !json[key].is_array())
      throw InputError(where + ": \"" + key + "\" must be an array (glTF 2.0)");
  // URIs of buffers and images: data: or inside the folder (symbolic links included).
  for (const char* kind : {"buffers", "images"}) {
    const Json& list = array_or_empty(json, kind);
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (!list[i].is_object() || !list[i].contains("uri") || !list[i]["uri"].is_string()) continue;
      const std::string uri = list[i]["uri"].get<std::string>();
      const std::string item =
          std::string(kind).substr(0, std::string(kind).size() - 1) + " " + std::to_string(i);
      std::string problem = uri_problem(uri);
      if (problem.empty() && !is_data_uri(uri)) {
        const fs::path p = fs::path(folder.empty() ? "." : folder) / uri_decode(uri);
        std::error_code ec;
        if (fs::exists(p, ec) && !files.allowed(p.string()))
          problem = "resolves outside the asset's folder (a symbolic link?) or to a non-file";
      }
      if (!problem.empty())
        throw InputError(where + ": " + item + " URI '" + uri.substr(0, 80) + "' " + problem +
                         "; glTF external files must be relative paths inside the asset's folder");
    }
  }
  const Json& meshes = array_or_empty(json, "meshes");
  check_mesh_limit(where, meshes.size());
  const Json& buffers = array_or_empty(json, "buffers");
  for (std::size_t i = 0; i < buffers.size(); ++i)
    if (const auto n = uint_field(buffers[i], "byteLength"))
      check_buffer_limit(where + " buffer " + std::to_string(i),
                         static_cast<std::size_t>(std::min<std::uint64_t>(*n, SIZE_MAX)));
  const Json& accessors = array_or_empty(json, "accessors");
  for (std::size_t i = 0; i < accessors.size(); ++i) {
    const auto count = uint_field(accessors[i], "count");
    const auto ct = uint_field(accessors[i], "componentType");
    const Json& a = accessors[i];
    const std::size_t comps = a.is_object() && a.contains("type") && a["type"].is_string()
                                  ? type_components(a["type"].get<std::string>())
                                  : 0;
    const std::size_t esize = ct ? component_bytes(*ct) * comps : 0;
    if (count && esize > 0 && *count > limits().max_buffer_bytes / esize) {
      // The declared size itself (saturated), so the message says how big the bomb is.
      const std::uint64_t bytes =
          *count > UINT64_MAX / esize ? UINT64_MAX : *count * static_cast<std::uint64_t>(esize);
      check_buffer_limit(where + " accessor " + std::to_string(i),
                         static_cast<std::size_t>(std::min<std::uint64_t>(bytes, SIZE_MAX)));
    }
  }
  // Per mesh: POSITION and index counts (sums over primitives) and the Draco path.
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const Json& prims = array_or_empty(meshes[m], "primitives");
    std::uint64_t vertices = 0, indices = 0;
    for (std::size_t p = 0; p < prims.size(); ++p) {
      const Json& prim = prims[p];
      if (!prim.is_object()) continue;
      const std::string what =
          "mesh " + std::to_string(m) + " primitive " + std::to_string(p) + " of " + where;
      auto count_of = [&](const Json& idx) -> std::uint64_t {
        if (!is_int(idx) || idx.get<std::int64_t>() < 0 ||
            static_cast<std::size_t>(idx.get<std::int64_t>()) >= accessors.size())
          return 0;
        return uint_field(accessors[static_cast<std::size_t>(idx.get<std::int64_t>())], "count")
            .value_or(0);
      };
      if (prim.contains("attributes") && prim["attributes"].is_object() &&
          prim["attributes"].contains("POSITION"))
        vertices += count_of(prim["attributes"]["POSITION"]);
      if (prim.contains("indices")) indices += count_of(prim["indices"]);
      check_vertex_limit("mesh " + std::to_string(m) + " of " + where,
                         static_cast<std::size_t>(std::min<std::uint64_t>(vertices, SIZE_MAX)));
      check_face_index_limit("mesh " + std::to_string(m) + " of " + where,
                             static_cast<std::size_t>(std::min<std::uint64_t>(indices, SIZE_MAX)));
      if (prim.contains("extensions") && prim["extensions"].is_object() &&
          prim["extensions"].contains("KHR_draco_mesh_compression"))
        check_draco_primitive(json, prim, prim["extensions"]["KHR_draco_mesh_compression"], what,
                              glb, files, folder.empty() ? "." : folder);
    }
  }
}

void check_after_tinygltf(const tinygltf::Model& model, const std::string& where) {
  for (std::size_t i = 0; i < model.buffers.size(); ++i)
    check_buffer_limit(where + " buffer " + std::to_string(i), model.buffers[i].data.size());
  for (std::size_t m = 0; m < model.meshes.size(); ++m) {
    std::size_t vertices = 0, indices = 0;
    for (const tinygltf::Primitive& p : model.meshes[m].primitives) {
      const auto pos = p.attributes.find("POSITION");
      if (pos != p.attributes.end() && pos->second >= 0 &&
          static_cast<std::size_t>(pos->second) < model.accessors.size())
        vertices += model.accessors[static_cast<std::size_t>(pos->second)].count;
      if (p.indices >= 0 && static_cast<std::size_t>(p.indices) < model.accessors.size())
        indices += model.accessors[static_cast<std::size_t>(p.indices)].count;
    }
    check_vertex_limit("mesh " + std::to_string(m) + " of " + where, vertices);
    check_face_index_limit("mesh " + std::to_string(m) + " of " + where, indices);
  }
}

}  // namespace cagemark::gltf
