#pragma once
/// \file compare.h
/// `cagemark distortion A B`: how far the surfaces of B are from those of A (paper Table 2).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "metrics/distortion.h"

namespace cagemark {

/// One pair of cages (mesh i of A, mesh i of B).
struct CageDistortion {
  std::string label;      ///< mesh i of A
  Distortion distortion;  ///< fractions of A's bounding box's largest side
  /// "limit surfaces (subdivision level N)" when the topologies agree, else "vertices of B to
  /// the surface of A (different topologies)".
  std::string method;
};

struct DistortionReport {
  std::string a, b;
  std::vector<CageDistortion> cages;
  /// The first pair's {"l1", "l2", "linf", "level", "samples", "method"}, plus "cages" (every
  /// pair, with its "label") when the assets hold more than one cage.
  nlohmann::json to_json() const;
};

/// Compares asset B to asset A (any formats), mesh by mesh. UsageError when the mesh counts
/// differ.
DistortionReport distortion_between(const std::string& a, const std::string& b, int level);

}  // namespace cagemark
