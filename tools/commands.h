#pragma once
/// \file commands.h
/// Command bodies: options in, one library call, report out. No CLI11 here (cli.cpp parses).
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "pipeline/attack.h"
#include "pipeline/embed.h"
#include "pipeline/refine.h"
#include "pipeline/verify.h"

namespace cagemark {

int cmd_embed(const EmbedOptions& o, bool json, std::ostream& out, std::ostream& err);
int cmd_verify(const VerifyOptions& o, bool json, std::ostream& out, std::ostream& err);

int cmd_attack(const AttackOptions& o, bool json, std::ostream& out, std::ostream& err);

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

int cmd_subdivide(const SubdivideOptions& o, bool json, std::ostream& out, std::ostream& err);

int cmd_convert(const std::string& in, const std::string& out_path, bool json, std::ostream& out,
                std::ostream& err);

}  // namespace cagemark
