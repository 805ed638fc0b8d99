// Loading: our own JSON parse (ordered, so that the write-back can keep the document as it
// was) next to tinygltf's (which loads the buffers, resolves URIs and decodes Draco).
#include "formats/gltf/gltf_document.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>

#include "core/error.h"
#include "formats/gltf/gltf_guard.h"
#include "formats/gltf/gltf_meshopt.h"

namespace cagemark::gltf {

namespace {

std::uint32_t le32(const std::string& b, std::size_t o) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i)
    v = (v << 8) | static_cast<unsigned char>(b[o + static_cast<std::size_t>(i)]);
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
    throw InputError(where + " is truncated: its GLB header says " +
                     std::to_string(le32(bytes, 8)) + " bytes, the file has " +
                     std::to_string(bytes.size()));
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
    if (name == "KHR_meshopt_compression")
      throw InputError("'" + path + "' requires " + name +
                       ", which this build cannot decode (it reads EXT_meshopt_compression); "
                       "decompress it first (e.g. `gltf-transform copy in.glb out.glb`)");
  }
}

/// File name given (for tinygltf only) to a meshopt fallback buffer without URI: tinygltf loads
/// every buffer, and this one is served as zeros of its byteLength, then filled by decoding.
/// The \x01 keeps it from naming any real file.
std::string fallback_name(std::size_t b) {
  return std::string("\x01") + "cagemark-meshopt-fallback-" + std::to_string(b);
}

/// tinygltf's file callbacks: the fallback names above answered here, all else by ConfinedFs.
struct FallbackFs {
  tinygltf::FsCallbacks inner;
  std::map<std::string, std::size_t> zeros;  ///< fallback name -> byte length

  const std::size_t* find(const std::string& path) const {
    const auto it = zeros.find(std::filesystem::path(path).filename().string());
    return it == zeros.end() ? nullptr : &it->second;
  }
  static bool exists(const std::string& p, void* u) {
    auto* self = static_cast<FallbackFs*>(u);
    return self->find(p) || self->inner.FileExists(p, self->inner.user_data);
  }
  static std::string expand(const std::string& p, void* u) {
    auto* self = static_cast<FallbackFs*>(u);
    return self->find(p) ? p : self->inner.ExpandFilePath(p, self->inner.user_data);
  }
  static bool read(std::vector<unsigned char>* out, std::string* err, const std::string& p,
                   void* u) {
    auto* self = static_cast<FallbackFs*>(u);
    if (const std::size_t* n = self->find(p)) {
      out->assign(*n, 0);
      return true;
    }
    return self->inner.ReadWholeFile(out, err, p, self->inner.user_data);
  }
  static bool write(std::string* err, const std::string& p, const std::vector<unsigned char>& c,
                    void* u) {
    auto* self = static_cast<FallbackFs*>(u);
    return self->inner.WriteWholeFile(err, p, c, self->inner.user_data);
  }
  tinygltf::FsCallbacks callbacks() {
    tinygltf::FsCallbacks c{};
    c.FileExists = &exists;
    c.ExpandFilePath = &expand;
    c.ReadWholeFile = &read;
    c.WriteWholeFile = &write;
    c.user_data = this;
    return c;
  }
};

void put_le32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

/// The GLB `bytes` with its JSON chunk replaced by `json` (the other chunks as they were).
std::string with_json_chunk(const std::string& bytes, const Json& json) {
  std::string js = json.dump();
  while (js.size() % 4) js.push_back(' ');
  const std::size_t rest = 20 + static_cast<std::size_t>(le32(bytes, 12));
  const std::string tail = rest < bytes.size() ? bytes.substr(rest) : std::string();
  std::string out = "glTF";
  put_le32(out, 2);
  put_le32(out, static_cast<std::uint32_t>(20 + js.size() + tail.size()));
  put_le32(out, static_cast<std::uint32_t>(js.size()));
  put_le32(out, 0x4E4F534Au);
  return out + js + tail;
}

/// EXT_meshopt_compression: every compressed view decoded into its (fallback) buffer of the model.
void decode_meshopt(Document& d, const std::vector<MeshoptView>& views) {
  const std::string where = "'" + d.path + "'";
  std::map<int, std::string> targets;
  for (const MeshoptView& v : views) {
    if (static_cast<std::size_t>(std::max(v.source_buffer, v.target_buffer)) >=
        d.model.buffers.size())
      throw InputError(where + ": buffer view " + std::to_string(v.view) +
                       " names a buffer that was not loaded");
    auto it = targets.find(v.target_buffer);
    if (it == targets.end()) {
      const auto& data = d.model.buffers[static_cast<std::size_t>(v.target_buffer)].data;
      it = targets.emplace(v.target_buffer, std::string(data.begin(), data.end())).first;
    }
    const auto& src = d.model.buffers[static_cast<std::size_t>(v.source_buffer)].data;
    decode_meshopt_view(v, std::string(src.begin(), src.end()), it->second, where);
  }
  for (auto& [b, bytes] : targets)
    d.model.buffers[static_cast<std::size_t>(b)].data.assign(bytes.begin(), bytes.end());
}

}  // namespace

bool is_data_uri(const std::string& uri) { return uri.rfind("data:", 0) == 0; }

std::string uri_decode(const std::string& uri) {
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() &&
        std::isxdigit(static_cast<unsigned char>(uri[i + 1])) &&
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

  // EXT_meshopt_compression: fallback buffers without data get a name tinygltf can load (as
  // zeros); the compressed views are decoded into them afterwards.
  const std::vector<MeshoptView> meshopt = meshopt_views(d.json, "'" + path + "'");
  const std::vector<bool> no_data = meshopt_fallback_without_data(d.json);
  FallbackFs fallback{files.callbacks(), {}};
  std::string patched;
  if (std::find(no_data.begin(), no_data.end(), true) != no_data.end()) {
    Json j = d.json;
    for (std::size_t b = 0; b < no_data.size(); ++b)
      if (no_data[b]) {
        j["buffers"][b]["uri"] = fallback_name(b);
        fallback.zeros[fallback_name(b)] = j["buffers"][b].value("byteLength", std::size_t(0));
      }
    patched = d.binary ? with_json_chunk(bytes, j) : j.dump();
  }
  const std::string& input = patched.empty() ? bytes : patched;

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&ignore_image, nullptr);
  loader.SetFsCallbacks(fallback.callbacks());
  std::string err, warn;
  const bool ok =
      d.binary ? loader.LoadBinaryFromMemory(&d.model, &err, &warn,
                                             reinterpret_cast<const unsigned char*>(input.data()),
                                             static_cast<unsigned int>(input.size()), d.base_dir)
               : loader.LoadASCIIFromString(&d.model, &err, &warn, input.data(),
                                            static_cast<unsigned int>(input.size()), d.base_dir);
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    throw InputError("'" + path + "' could not be loaded as glTF 2.0: " + err);
  }
  check_after_tinygltf(d.model, "'" + path + "'");
  if (!meshopt.empty()) decode_meshopt(d, meshopt);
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
    // A fallback buffer without URI has no bytes of its own (the model holds the decoded ones).
    if (i < no_data.size() && no_data[i])
      d.buffers.emplace_back();
    else
      d.buffers.emplace_back(reinterpret_cast<const char*>(data.data()), len);
  }
  return d;
}

}  // namespace cagemark::gltf
