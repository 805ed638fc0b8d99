#pragma once
/// \file draco_sweep.h
/// The compression sweep (`cagemark bench-draco`): how much position quantisation by an asset
/// pipeline a mark survives. For every cage of every asset (glTF/GLB, Draco, OBJ, OFF, PLY,
/// USDA), `trials` embeddings with random messages and keys, then
///  - "draco": compress + decompress with Draco (formats/draco/draco_attack.h: edgebreaker,
///    Q position bits, order changed, duplicates merged) for Q in `draco_bits`, and
///  - "khr_mesh_quantization": positions stored as KHR_mesh_quantization integers as gltfpack
///    writes them (one uniform grid of 2^N − 1 steps over the largest bounding-box side, the
///    dequantisation left in the node transform, which a reader of the mesh does not apply),
///    for N in `quantization_bits`;
/// then verification as `cagemark verify` does it (correspondence, global fit, extraction).
/// Reported per asset, cage and variant: the lowest Q (N) at which every trial decoded the
/// whole message, at that setting and at every finer one.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/suspect.h"
#include "watermark/options.h"

namespace cagemark {

struct DracoSweepVariant {
  std::string name;
  WatermarkOptions options;
  Align align = Align::Affine;  ///< verify's global fit
};
/// "lff+conv" (the paper: no spreading, no scrambling, Eq. 19's mean; similarity fit, as the
/// paper registers rigidly) and "cagemark" (the defaults of `cagemark embed` / `verify`).
std::vector<DracoSweepVariant> draco_sweep_variants();

struct DracoSweepConfig {
  std::vector<std::string> assets;
  std::vector<DracoSweepVariant> variants = draco_sweep_variants();
  std::vector<int> draco_bits = {16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4};
  std::vector<int> quantization_bits = {16, 14, 12, 10, 8};
  std::size_t trials = 10;
  std::size_t bits = 32;
  double alpha = kDefaultAlpha;
  std::uint64_t seed = 2007;
  int jobs = 0;  ///< 0 = all cores (TBB); results do not depend on it
};

struct DracoSweepRow {
  std::string asset, cage, attack, variant;
  int bits = 0;  ///< Q or N
  std::size_t vertices = 0, trials = 0;
  double decoded_fraction = 0;   ///< trials whose whole message came back
  double detected_fraction = 0;  ///< trials with false-alarm probability < 1e-6
  double mean_bits_matched = 0, mean_correlation = 0;
};

struct DracoSweepSummary {
  std::string asset, cage, variant;
  std::size_t vertices = 0;
  int lowest_draco = 0;         ///< 0: not even at the finest Q of the sweep
  int lowest_quantization = 0;  ///< 0: not even at the finest N
};

struct DracoSweepResult {
  std::vector<DracoSweepRow> rows;
  std::vector<DracoSweepSummary> summary;
  std::vector<std::string> skipped;  ///< "asset / cage: reason" (e.g. too small for the payload)
  std::size_t trials = 0, bits = 0;
};

/// `progress(done, total)` counts cages, called from the calling thread.
DracoSweepResult run_draco_sweep(
    const DracoSweepConfig& config,
    const std::function<void(std::size_t, std::size_t)>& progress = {});

std::string draco_sweep_csv(const DracoSweepResult& r);
std::string draco_summary_csv(const DracoSweepResult& r);
/// Markdown table of the summary (for the README).
std::string draco_summary_markdown(const DracoSweepResult& r);
/// One SVG per cage: fraction of trials decoded (%) against bits, one line per variant and
/// attack (Draco solid, KHR_mesh_quantization dashed).
std::string draco_sweep_svg(const DracoSweepResult& r, const std::string& asset,
                            const std::string& cage);

}  // namespace cagemark
