#pragma once
/// \file gltf_document.h
/// Internal to formats/gltf: a glTF 2.0 file (.gltf or .glb) as loaded — the JSON exactly as read
/// (key order kept; the write-back edits a copy of it), the original bytes of every buffer, and
/// tinygltf's parse of it, where Draco-compressed primitives are already decoded (tinygltf
/// appends the decoded data as extra buffers and buffer views after the file's own).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "formats/gltf/tinygltf.h"

namespace cagemark::gltf {

using Json = nlohmann::ordered_json;

struct Document {
  std::string path;                  ///< the file read
  std::string base_dir;              ///< its folder: external URIs are relative to it
  bool binary = false;               ///< read from a GLB
  Json json;                         ///< the JSON as read
  tinygltf::Model model;             ///< tinygltf's parse (Draco decoded)
  std::vector<std::string> buffers;  ///< bytes of json["buffers"][i] (byteLength each)
};

/// Parses `bytes` (the content of `path`) as GLB or glTF JSON, loading external and data:
/// buffers. InputError with tinygltf's message on malformed input, and for files needing a
/// geometry extension this build cannot decode (EXT/KHR_meshopt_compression).
Document load_document(const std::string& path, const std::string& bytes);

/// Percent-decoding of a relative URI reference ("a%20b.bin" -> "a b.bin").
std::string uri_decode(const std::string& uri);
/// Percent-encoding of a file name for a URI (unreserved characters kept).
std::string uri_encode(const std::string& name);
/// True for "data:" URIs.
bool is_data_uri(const std::string& uri);

}  // namespace cagemark::gltf
