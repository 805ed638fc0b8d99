// GLB / glTF containers and their sibling files. The JSON and the buffers arrive edited; here
// they are laid out: GLB puts buffer 0 in the BIN chunk (its uri cleared, as the GLB spec wants),
// .gltf writes every external buffer and image next to the output under its own URI, so the
// document's references stay unchanged.
#include <filesystem>

#include "core/error.h"
#include "core/file_io.h"
#include "formats/gltf/gltf_asset.h"
#include "formats/gltf/gltf_meshopt.h"

namespace cagemark::gltf {

namespace fs = std::filesystem;

namespace {

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < in.size(); i += 3) {
    const std::uint32_t b0 = static_cast<unsigned char>(in[i]);
    const std::uint32_t b1 = i + 1 < in.size() ? static_cast<unsigned char>(in[i + 1]) : 0;
    const std::uint32_t b2 = i + 2 < in.size() ? static_cast<unsigned char>(in[i + 2]) : 0;
    const std::uint32_t v = (b0 << 16) | (b1 << 8) | b2;
    out.push_back(t[(v >> 18) & 63]);
    out.push_back(t[(v >> 12) & 63]);
    out.push_back(i + 1 < in.size() ? t[(v >> 6) & 63] : '=');
    out.push_back(i + 2 < in.size() ? t[v & 63] : '=');
  }
  return out;
}

void put_le32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

/// A relative URI path that stays inside its folder (no absolute path, no "..").
bool stays_inside(const fs::path& rel) {
  if (rel.empty() || rel.is_absolute()) return false;
  for (const auto& part : rel)
    if (part == "..") return false;
  return true;
}

}  // namespace

std::vector<WrittenFile> write_container(const Document& source, Json json,
                                         std::vector<std::string> buffers,
                                         const std::vector<bool>& changed,
                                         const std::string& output) {
  std::string ext = fs::path(output).extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const bool binary = ext == ".glb";
  const fs::path out_dir = fs::path(output).parent_path();
  const fs::path src_dir = source.path.empty() ? fs::path() : fs::path(source.path).parent_path();
  const std::string stem = fs::path(output).stem().string();
  std::vector<WrittenFile> siblings;

  // A sibling name of our own, for buffers that have no URI (GLB's BIN going to .gltf) or whose
  // URI would overwrite an input file or leave the output folder.
  auto own_name = [&](std::size_t i) {
    std::string name = stem + (buffers.size() > 1 ? "_" + std::to_string(i) : "") + ".bin";
    for (int k = 1; !source.path.empty() && fs::exists(src_dir / name) &&
                    same_file((src_dir / name).string(), (out_dir / name).string());
         ++k)
      name = stem + "_cagemark" + std::to_string(k) + ".bin";
    return name;
  };

  const std::vector<bool> no_data = meshopt_fallback_without_data(json);
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    Json& bj = json["buffers"][i];
    if (i < no_data.size() && no_data[i] && !(binary && i == 0))
      continue;  // meshopt fallback: no bytes, no file
    const std::string uri =
        bj.contains("uri") && bj["uri"].is_string() ? bj["uri"].get<std::string>() : "";
    if (binary && i == 0) {
      bj.erase("uri");  // buffer 0 is the BIN chunk
      continue;
    }
    if (!uri.empty() && is_data_uri(uri)) {
      if (changed[i]) {
        const std::size_t comma = uri.find(',');
        bj["uri"] = uri.substr(0, comma == std::string::npos ? 0 : comma + 1) + base64(buffers[i]);
      }
      continue;
    }
    fs::path rel = uri.empty() ? fs::path() : fs::path(uri_decode(uri));
    bool rename = uri.empty() || !stays_inside(rel);
    if (!rename && changed[i] && !source.path.empty() &&
        (same_file((src_dir / rel).string(), (out_dir / rel).string()) ||
         same_file((out_dir / rel).string(), output)))
      rename = true;  // never overwrite the input's own buffer with marked data
    if (rename) {
      const std::string name = own_name(i);
      bj["uri"] = uri_encode(name);
      rel = name;
    }
    siblings.push_back({(out_dir / rel).string(), buffers[i]});
  }

  // Images stay as they are, next to the output under their URIs (never decoded).
  if (json.contains("images") && json["images"].is_array() && !source.path.empty())
    for (const Json& im : json["images"]) {
      if (!im.contains("uri") || !im["uri"].is_string()) continue;
      const std::string uri = im["uri"].get<std::string>();
      const fs::path rel = uri_decode(uri);
      if (is_data_uri(uri) || !stays_inside(rel)) continue;
      const fs::path src = src_dir / rel, dst = out_dir / rel;
      std::error_code ec;
      if (!fs::is_regular_file(src, ec) || same_file(src.string(), dst.string())) continue;
      siblings.push_back({dst.string(), read_file(src.string())});
    }

  std::string main;
  if (binary) {
    std::string js = json.dump();
    while (js.size() % 4) js.push_back(' ');
    std::string bin = buffers.empty() ? std::string() : buffers[0];
    while (bin.size() % 4) bin.push_back('\0');
    const std::size_t total = 12 + 8 + js.size() + (buffers.empty() ? 0 : 8 + bin.size());
    if (total > 0xffffffffull)
      throw UsageError("the GLB would be " + std::to_string(total) +
                       " bytes; GLB is limited to 4 GiB");
    main.reserve(total);
    main += "glTF";
    put_le32(main, 2);
    put_le32(main, static_cast<std::uint32_t>(total));
    put_le32(main, static_cast<std::uint32_t>(js.size()));
    put_le32(main, 0x4E4F534Au);  // "JSON"
    main += js;
    if (!buffers.empty()) {
      put_le32(main, static_cast<std::uint32_t>(bin.size()));
      put_le32(main, 0x004E4942u);  // "BIN\0"
      main += bin;
    }
  } else {
    main = json.dump(2) + "\n";
  }
  std::vector<WrittenFile> files{{output, std::move(main)}};
  files.insert(files.end(), siblings.begin(), siblings.end());
  return files;
}

}  // namespace cagemark::gltf
