#pragma once
/// \file registry.h
/// Every attack cagemark knows, named once: the CLI's `attack` flags and their help, the
/// robustness bench's attacks and strengths, the JSON names of applied attacks and the docs'
/// attack table all come from this list.
#include <string>
#include <vector>

#include "core/prf.h"
#include "mesh/cage.h"

namespace cagemark {

enum class AttackKind {
  Noise,
  NoiseSym,
  Scale,
  Quantize,
  Similarity,
  Reorder,
  Draco,
  Subdivide,
  Triangulate,
  Simplify,
  SimplifyTo,
  Smooth,
  Remesh,
  Symmetrise
};

/// What an attack's flag takes.
enum class AttackValue { None, Real, Integer };

struct AttackSpec {
  AttackKind kind;
  const char* name;  ///< flag "--<name>", bench and JSON name (JSON: '-' becomes '_')
  const char* help;  ///< one line for --help and the docs, with the value's meaning
  AttackValue value;
  double min = 0, max = 0;  ///< accepted values (inclusive)
  /// Robustness bench (paper Figs. 11-13): the strengths swept, weakest first, and the plot's
  /// axis label; empty for attacks the bench does not run.
  std::vector<double> bench_strengths;
  const char* plot_label = nullptr;
};

/// Every attack, in the order `cagemark attack --help` lists them.
const std::vector<AttackSpec>& attack_specs();
const AttackSpec& attack_spec(AttackKind kind);
/// The attack named `name` ("noise-sym"), or nullptr.
const AttackSpec* find_attack(const std::string& name);
/// The attacks of the robustness bench, in its order.
std::vector<const AttackSpec*> bench_attacks();
/// "--noise, --noise-sym, ..." (every attack) for messages.
std::string attack_flags();
/// JSON key of an applied attack: the name with '-' as '_' ("noise_sym").
std::string attack_json_name(const AttackSpec& spec);

/// True for the attacks that move vertices and keep the connectivity (noise, noise-sym, scale,
/// quantize, similarity).
bool moves_positions_only(AttackKind kind);
/// Applies a positions-only attack (moves_positions_only) of strength `value`. `similarity_scale`
/// receives the random similarity's scale when kind is Similarity.
Positions attack_positions(AttackKind kind, double value, const Positions& p, DetRng& rng,
                           double* similarity_scale = nullptr);

}  // namespace cagemark
