#include "pipeline/attack.h"

#include <cmath>
#include <memory>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "core/error.h"
#include "core/file_io.h"
#include "formats/asset.h"
#include "formats/draco/draco_attack.h"

namespace cagemark {

namespace {

/// The asset's cages as the chain changes them.
struct ChainState {
  const Asset* asset = nullptr;
  std::vector<Topology> topology;
  std::vector<Positions> positions;
  std::vector<bool> retopo;  ///< connectivity changed: the tags no longer apply
  bool relabelled = false;   ///< some cage no longer has the input's numbering

  /// Mesh i as a Cage for the connectivity attacks; after any relabelling only its scheme and
  /// boundary rule still hold.
  Cage current(std::size_t i) const {
    Cage c = asset->meshes[i].cage;
    c.topology = topology[i];
    c.positions = positions[i];
    if (retopo[i]) {
      SubdivTags t;
      t.scheme = c.tags.scheme;
      t.scheme_given = c.tags.scheme_given;
      t.boundary = c.tags.boundary;
      c.tags = t;
    }
    return c;
  }
  void take(std::size_t i, Cage c) {
    topology[i] = std::move(c.topology);
    positions[i] = std::move(c.positions);
    retopo[i] = true;
    relabelled = true;
  }
};

ChainState start_chain(Asset& asset) {
  // --subdivide uses each cage's scheme, resolved as embed resolved it (resolve_default_scheme).
  for (AssetMesh& m : asset.meshes) resolve_default_scheme(m.cage);
  ChainState s;
  s.asset = &asset;
  for (const AssetMesh& m : asset.meshes) {
    s.topology.push_back(m.cage.topology);
    s.positions.push_back(m.cage.positions);
  }
  s.retopo.assign(s.positions.size(), false);
  return s;
}

/// Applies one step to mesh i; returns the similarity's scale for Similarity (else 0).
double apply_step(const AttackStep& step, std::size_t i, ChainState& s, DetRng& rng) {
  Positions& p = s.positions[i];
  switch (step.kind) {
    case AttackKind::Subdivide:
      s.take(i, subdivide_mesh(s.current(i), static_cast<int>(step.value)));
      break;
    case AttackKind::Triangulate:
      s.take(i, triangulate_mesh(s.current(i)));
      break;
    case AttackKind::Simplify: {
      const auto target =
          static_cast<std::size_t>(std::llround(step.value * static_cast<double>(p.rows())));
      s.take(i, simplify_mesh(s.current(i), std::max<std::size_t>(4, target)));
      break;
    }
    case AttackKind::SimplifyTo:
      s.take(i, simplify_mesh(s.current(i), static_cast<std::size_t>(step.value)));
      break;
    case AttackKind::Smooth:
      s.take(i, smooth_mesh(s.current(i), static_cast<int>(step.value)));
      break;
    case AttackKind::Remesh:
      s.take(i, remesh_mesh(s.current(i)));
      break;
    case AttackKind::Symmetrise:
      p = symmetrise_positions(s.topology[i], p, step.value);
      break;
    case AttackKind::Reorder: {
      Reordered r = reorder(s.topology[i], p, rng);
      s.topology[i] = std::move(r.topology);
      p = std::move(r.positions);
      s.relabelled = true;
      break;
    }
    case AttackKind::Draco: {
      DracoRoundTrip r = draco_roundtrip(s.topology[i], p, static_cast<int>(step.value));
      s.topology[i] = std::move(r.topology);
      p = std::move(r.positions);
      s.relabelled = true;
      break;
    }
    default: {
      double scale = 0;
      p = attack_positions(step.kind, step.value, p, rng, &scale);
      return scale;
    }
  }
  return 0;
}

/// What the report says of a step: {"<name>": value}, as the value's kind has it.
nlohmann::json applied_entry(const AttackStep& step, double similarity_scale) {
  const AttackSpec& spec = attack_spec(step.kind);
  const std::string key = attack_json_name(spec);
  if (step.kind == AttackKind::Similarity) return {{key, {{"scale", similarity_scale}}}};
  if (step.kind == AttackKind::Remesh)
    return {{key, {{"target_edge", "mean edge length"}, {"iterations", 5}}}};
  if (spec.value == AttackValue::None) return {{key, true}};
  if (spec.value == AttackValue::Integer) return {{key, static_cast<long long>(step.value)}};
  return {{key, step.value}};
}

std::vector<WrittenFile> attacked_files(const ChainState& s, const Asset& asset,
                                        const std::string& output) {
  // Same connectivity: the asset's own writer keeps every byte but the coordinates.
  if (!s.relabelled) return write_asset_as(asset, output, s.positions, {});
  std::vector<Cage> cages;
  for (std::size_t i = 0; i < s.positions.size(); ++i) {
    Cage c = asset.meshes[i].cage;
    c.topology = s.topology[i];
    c.positions = s.positions[i];
    c.tags = SubdivTags{};  // tags index the old labels; an attacker drops them
    c.tags.scheme = asset.meshes[i].cage.tags.scheme;
    cages.push_back(std::move(c));
  }
  return serialize_asset(cages, asset_format_from_path(output, ""), output);
}

}  // namespace

nlohmann::json AttackReport::to_json() const {
  return {{"output", output}, {"attacks", applied}, {"seed", seed}};
}

AttackReport attack_file(const AttackOptions& o) {
  if (o.steps.empty()) throw UsageError("attack needs at least one of " + attack_flags());
  if (same_file(o.input, o.output))
    throw UsageError("output '" + o.output +
                     "' is the input file; cagemark never overwrites its input");
  (void)asset_format_from_path(o.output, "");  // refuse an unknown output extension before any work
  const std::unique_ptr<Asset> asset = read_asset(o.input);
  ChainState s = start_chain(*asset);
  DetRng rng(o.seed);
  AttackReport r;
  r.output = o.output;
  r.seed = o.seed;
  for (const AttackStep& step : o.steps) {
    double scale0 = 0;  // every cage takes the step, in mesh order, from the one random stream
    for (std::size_t i = 0; i < s.positions.size(); ++i) {
      const double scale = apply_step(step, i, s, rng);
      if (i == 0) scale0 = scale;
    }
    r.applied.push_back(applied_entry(step, scale0));
  }
  for (const WrittenFile& f : attacked_files(s, *asset, o.output)) {
    write_file_atomic(f.path, f.bytes);
    r.files.push_back(f.path);
  }
  return r;
}

}  // namespace cagemark
