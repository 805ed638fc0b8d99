#pragma once
/// \file fuzz_cage.h
/// The body of the OBJ, OFF and PLY targets: parse, and on success check the two write paths
/// a marked file takes — the in-place coordinate rewrite and the fresh serialisation — against
/// a second parse (same topology; fresh OBJ also the exact positions).
#include "formats/cage_io.h"
#include "fuzz/fuzz_common.h"

namespace cagemark::fuzz {

inline void fuzz_cage(const std::uint8_t* data, std::size_t size, CageFormat format) {
  init();
  const std::string bytes = as_string(data, size);
  guarded([&] {
    // The name selects the OBJ scheme by prefix, as a file name would.
    const CageDocument doc = parse_cage(bytes, format, "catmark_fuzz");
    const Cage& c = doc.cage;
    require(static_cast<std::size_t>(c.positions.rows()) == c.num_vertices(),
            "one position row per vertex");

    // The marked write-back: every coordinate moves, the rest of the file stays.
    Positions moved = c.positions;
    moved.array() += 0.25;
    std::string rewritten;
    try {
      rewritten = rewrite_positions(doc, moved);
    } catch (const UsageError&) {
      return;  // a value the file's own type cannot hold (integer PLY, float overflow): refused
    }
    const CageDocument back = parse_cage(rewritten, format, "catmark_fuzz");
    require(back.cage.topology == c.topology, "rewrite_positions keeps the topology");

    // A fresh OBJ keeps topology and positions exactly (shortest round-trip decimals).
    const CageDocument obj =
        parse_cage(serialize_cage(c, CageFormat::Obj), CageFormat::Obj, "fuzz");
    require(obj.cage.topology == c.topology, "fresh OBJ keeps the topology");
    require(obj.cage.positions == c.positions, "fresh OBJ keeps the positions exactly");
  });
}

}  // namespace cagemark::fuzz
