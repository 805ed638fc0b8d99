#pragma once
/// \file commands.h
/// Command bodies: options in, one library call, report out. No CLI11 here (cli.cpp parses).
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "pipeline/embed.h"
#include "pipeline/verify.h"

namespace cagemark {

int cmd_embed(const EmbedOptions& o, bool json, std::ostream& out, std::ostream& err);
int cmd_verify(const VerifyOptions& o, bool json, std::ostream& out, std::ostream& err);

/// One attack of a chain, applied in command-line order.
struct AttackStep {
  enum Kind {
    Noise, NoiseSym, Scale, Quantize, Similarity, Reorder, Draco,
    // Connectivity attacks (attacks/tessellate.h): value = levels, fraction, vertices, iterations.
    Subdivide, Triangulate, Simplify, SimplifyTo, Smooth, Remesh,
    Symmetrise  ///< value = per-vertex tolerance (fraction of the bbox side)
  } kind;
  double value = 0;
};
struct AttackArgs {
  std::string input, output;
  std::vector<AttackStep> steps;
  std::uint64_t seed = 1;
  bool json = false;
};
int cmd_attack(const AttackArgs& a, std::ostream& out, std::ostream& err);

int cmd_inspect(const std::string& path, bool json, std::ostream& out, std::ostream& err);
int cmd_distortion(const std::string& a, const std::string& b, int level, bool json,
                   std::ostream& out, std::ostream& err);
/// `cagemark bench-draco`: the Draco / KHR_mesh_quantization sweep (robustness/draco_sweep.h),
/// written as draco_sweep.csv, draco_summary.csv, draco_summary.md and one SVG per cage.
struct BenchDracoArgs {
  std::vector<std::string> assets;
  std::string out_dir = "results/draco";
  std::size_t trials = 10;
  std::uint64_t seed = 2007;
  int jobs = 0;
  std::size_t bits = 32;
  double alpha = 0.005;
};
int cmd_bench_draco(const BenchDracoArgs& a, std::ostream& out, std::ostream& err);

/// `cagemark subdivide IN OUT --levels N [--limit] [--triangulate]`: every cage of the asset
/// refined with its own scheme and tags (OpenSubdiv), written as a dense mesh without tags.
struct SubdivideArgs {
  std::string input, output;
  int levels = 1;
  bool limit = false;
  bool triangulate = false;
  bool json = false;
};
int cmd_subdivide(const SubdivideArgs& a, std::ostream& out, std::ostream& err);

int cmd_convert(const std::string& in, const std::string& out_path, bool json, std::ostream& out,
                std::ostream& err);

}  // namespace cagemark
