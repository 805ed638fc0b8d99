// `cagemark bench` (robustness, paper Figs. 11-13) and `cagemark bench-draco` (compression sweep).
#include <memory>
#include <sstream>

#include "bench_command.h"
#include "cli_app.h"
#include "commands.h"

namespace cagemark::cli {

namespace {

std::string bench_attack_names() {
  std::string s;
  for (const AttackSpec* a : bench_attacks()) s += (s.empty() ? "" : ",") + std::string(a->name);
  return s;
}

void add_bench(CLI::App& app, Commands& commands) {
  struct Flags {
    BenchArgs a;
    std::string attacks;
  };
  auto f = std::make_shared<Flags>();
  BenchArgs& a = f->a;
  CLI::App* b = app.add_subcommand(
      "bench", "Robustness bench (paper Figs. 11-13): attacks x strengths x variants, CSV + SVG");
  b->add_option("cages", a.cages, "Cages to test (OBJ/OFF/PLY)")->required();
  b->add_option("--out,-o", a.out_dir,
                "Folder for robustness.csv, distortion.csv and one SVG per cage and attack")
      ->default_val("results/robustness");
  b->add_option("--trials", a.trials, "Random messages and keys per point (paper: 100)")
      ->default_val(100)
      ->check(CLI::Range(1, 100000));
  b->add_option("--seed", a.seed, "Seed; the results are the same for a seed whatever --jobs")
      ->default_val(2007);
  b->add_option("--jobs,-j", a.jobs, "Worker threads (0 = all cores)")->default_val(0);
  b->add_option("--attacks", f->attacks,
                "Comma-separated subset of " + bench_attack_names() + " (default all)");
  b->add_option("--bits,-k", a.bits, "Payload bits (paper: 32)")
      ->default_val(32)
      ->check(CLI::Range(1, 64));
  b->add_option("--strength,-a", a.alpha, "Strength alpha (paper: 0.005)")->default_val(0.005);
  commands.push_back({b, [f](std::ostream& out, std::ostream& err) {
                        std::stringstream ss(f->attacks);
                        std::string item;
                        while (std::getline(ss, item, ','))
                          if (!item.empty()) f->a.attacks.push_back(item);
                        return run_bench_command(f->a, out, err);
                      }});
}

void add_bench_draco(CLI::App& app, Commands& commands) {
  auto a = std::make_shared<BenchDracoArgs>();
  CLI::App* b =
      app.add_subcommand("bench-draco",
                         "Compression sweep: lowest Draco Q (16..4) and KHR_mesh_quantization bits "
                         "(16..8) at which the mark still decodes 100%, CSV + SVG + Markdown");
  b->add_option("assets", a->assets,
                "Assets to test (glTF/GLB, .drc, OBJ/OFF/PLY, USDA); every cage large enough")
      ->required();
  b->add_option("--out,-o", a->out_dir,
                "Folder for draco_sweep.csv, draco_summary.csv/.md and one SVG per cage")
      ->default_val("results/draco");
  b->add_option("--trials", a->trials, "Random messages and keys per cage")
      ->default_val(10)
      ->check(CLI::Range(1, 100000));
  b->add_option("--seed", a->seed, "Seed; the results are the same for a seed whatever --jobs")
      ->default_val(2007);
  b->add_option("--jobs,-j", a->jobs, "Worker threads (0 = all cores)")->default_val(0);
  b->add_option("--bits,-k", a->bits, "Payload bits")->default_val(32)->check(CLI::Range(1, 64));
  b->add_option("--strength,-a", a->alpha, "Strength alpha")->default_val(0.005);
  commands.push_back(
      {b, [a](std::ostream& out, std::ostream& err) { return cmd_bench_draco(*a, out, err); }});
}

}  // namespace

void add_bench_commands(CLI::App& app, Commands& commands) {
  add_bench(app, commands);
  add_bench_draco(app, commands);
}

}  // namespace cagemark::cli
