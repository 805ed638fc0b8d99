#pragma once
/// \file refine.h
/// `cagemark subdivide`: every cage of an asset refined with its own scheme and tags
/// (OpenSubdiv) and written as a dense mesh without tags.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace cagemark {

struct SubdivideOptions {
  std::string input, output;
  int levels = 2;
  bool limit = false;        ///< every refined vertex on the limit surface
  bool triangulate = false;  ///< split the refined quads along their shorter diagonal
};

struct SubdivideReport {
  SubdivideOptions options;
  /// Per cage: {"name", "vertices", "faces", "scheme"} of the refined mesh.
  nlohmann::json meshes = nlohmann::json::array();
  std::vector<std::string> files;  ///< every file written, output first
  nlohmann::json to_json() const;  ///< {"output", "levels", "limit", "triangulate", "meshes"}
};

/// Refines every cage of `input` (the scheme resolved as embed resolves it) and writes `output`.
SubdivideReport subdivide_file(const SubdivideOptions& options);

}  // namespace cagemark
