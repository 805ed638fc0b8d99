// Loading: our own JSON parse (ordered, so that the write-back can keep the document as it
// was) next to tinygltf's (which loads the buffers, resolves URIs and decodes Draco).
#include "formats/gltf/gltf_document.h"

#include <cstring>
#include <filesystem>

#include "core/error.h"
#include "formats/gltf/gltf_guard.h"

namespace cagemark::gltf {

namespace {

std::uint32_t le32(const std::string& b, std::size_t o) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[o + static_cast<std::size_t>(i)]);
  return v;
}

/// The JSON chunk of a GLB (header and chunk bounds checked).
std::string glb_json_chunk(const std::string& bytes, const std::string& path) {
  const std::string where = "'" + path + "'";
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0)
    throw InputError(where + " is not a GLB file (no 'glTF' header)");
  if (le32(bytes, 4) != 2)
    throw InputError(where + " is GLB version " + std::to_string(le32(bytes, 4)) +
                     "; only glTF 2.0 GLB files are supported");
  if (le32(bytes, 8) > bytes.size())
    throw InputError(where + " is truncated: its GLB header says " + std::to_string(le32(bytes, 8)) +
                     " bytes, the file has " + std::to_string(bytes.size()));
  const std::uint32_t n = le32(bytes, 12);
  if (le32(bytes, 16) != 0x4E4F534Au || 20 + static_cast<std::size_t>(n) > bytes.size())
    throw InputError(where + ": the first GLB chunk must be the JSON chunk, within the file");
  return bytes.substr(20, n);
}

bool ignore_image(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                  const unsigned char*, int, void*) {
  return true;  // geometry only: image bytes are copied on write, never decoded
}

void refuse_unsupported(const Json& j, const std::string& path) {
  if (!j.contains("extensionsRequired") || !j["extensionsRequired"].is_array()) return;
  for (const auto& e : j["extensionsRequired"]) {
    if (!e.is_string()) continue;
    const std::string name = e.get<std::string>();
    if (name == "EXT_meshopt_compression" || name == "KHR_meshopt_compression")
      throw InputError("'" + path + "' requires " + name +
                       ", which this build cannot decode; decompress it first (e.g. "
                       "`gltf-transform copy in.glb out.glb` or `gltfpack -noq` without -c)");
  }
}

}  // namespace

bool is_data_uri(const std::string& uri) { return uri.rfind("data:", 0) == 0; }

std::string uri_decode(const std::string& uri) {
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(static_cast<unsigned char>(uri[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(uri[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(uri.substr(i + 1, 2), nullptr, 16)));
      i += 2;
    } else {
      out.push_back(uri[i]);
    }
  }
  return out;
}

std::string uri_encode(const std::string& name) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : name) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
      out.push_back(static_cast<char>(c));
    } else {
      out.push_back('%');
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 15]);
    }
  }
  return out;
}

Document load_document(const std::string& path, const std::string& bytes) {
  Document d;
  d.path = path;
  d.base_dir = std::filesystem::path(path).parent_path().string();
  d.binary = bytes.size() >= 4 && bytes.compare(0, 4, "glTF") == 0;
  const std::string text = d.binary ? glb_json_chunk(bytes, path) : bytes;
  try {
    d.json = parse_json_limited(text, "'" + path + "'");
  } catch (const nlohmann::json::exception& e) {
    throw InputError("'" + path + "' is not valid glTF JSON: " + e.what());
  }
  if (!d.json.is_object() || !d.json.contains("asset"))
    throw InputError("'" + path + "' is not a glTF 2.0 document (no \"asset\" object)");
  refuse_unsupported(d.json, path);
  // Hostile input: URIs, limits and tinygltf's unchecked Draco path first; its file access ours.
  ConfinedFs files(path);
  static const std::string kNoGlb;
  check_before_tinygltf(d.json, d.binary ? bytes : kNoGlb, files, path);

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&ignore_image, nullptr);
  loader.SetFsCallbacks(files.callbacks());
  std::string err, warn;
  const bool ok =
      d.binary ? loader.LoadBinaryFromMemory(&d.model, &err, &warn,
                                              reinterpret_cast<const unsigned char*>(bytes.data()),
                                              static_cast<unsigned int>(bytes.size()), d.base_dir)
               : loader.LoadASCIIFromString(&d.model, &err, &warn, bytes.data(),
                                            static_cast<unsigned int>(bytes.size()), d.base_dir);
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    throw InputError("'" + path + "' could not be loaded as glTF 2.0: " + err);
  }
  check_after_tinygltf(d.model, "'" + path + "'");
  const std::size_t nb = d.json.contains("buffers") ? d.json["buffers"].size() : 0;
  if (d.model.buffers.size() < nb)
    throw InputError("'" + path + "': not every buffer could be loaded");
  for (std::size_t i = 0; i < nb; ++i) {
    const Json& b = d.json["buffers"][i];
    const std::size_t len = b.value("byteLength", std::size_t(0));
    const auto& data = d.model.buffers[i].data;
    if (data.size() < len)
      throw InputError("'" + path + "': buffer " + std::to_string(i) + " declares " +
                       std::to_string(len) + " bytes but holds " + std::to_string(data.size()));
    d.buffers.emplace_back(reinterpret_cast<const char*>(data.data()), len);
  }
  return d;
}

}  // namespace cagemark::gltf
