#pragma once
/// \file sampling.h
/// Deterministic point samples on triangle meshes, uniform by area (so registration and level
/// scores weigh every part of a surface alike, however it is tessellated).
#include <array>
#include <cstdint>
#include <vector>

#include "mesh/cage.h"

namespace cagemark {

/// `count` points (count by 3) uniform by area on the triangles; DetRng(seed) drives both the
/// triangle choice (inverse CDF on cumulative areas) and the position (square-root barycentric
/// trick), two draws per coordinate pair, point by point. Zero-area triangles are never chosen.
/// Throws InputError when the total area is zero or an index is out of range.
Positions area_samples(const Positions& vertices,
                       const std::vector<std::array<std::uint32_t, 3>>& triangles,
                       std::size_t count, std::uint64_t seed);

/// Total area of the triangles (units²).
double total_area(const Positions& vertices,
                  const std::vector<std::array<std::uint32_t, 3>>& triangles);

}  // namespace cagemark
