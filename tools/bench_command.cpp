#include "bench_command.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "core/file_io.h"
#include "robustness/bench.h"

namespace cagemark {

int run_bench_command(const BenchArgs& a, std::ostream& out, std::ostream& err) {
  BenchConfig cfg;
  cfg.cage_paths = a.cages;
  cfg.trials = a.trials;
  cfg.seed = a.seed;
  cfg.jobs = a.jobs;
  cfg.bits = a.bits;
  cfg.alpha = a.alpha;
  if (!a.attacks.empty()) cfg.attacks = bench_attacks_named(a.attacks);
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) throw OutputError("cannot create folder '" + a.out_dir + "': " + ec.message());
  const bool tty = ::isatty(2);
  BenchResult r = run_bench(cfg, [&](std::size_t done, std::size_t total) {
    if (tty) err << "\rbench: " << done << "/" << total << " attack points" << std::flush;
  });
  if (tty) err << "\n";
  write_file_atomic(a.out_dir + "/robustness.csv", bench_csv(r));
  write_file_atomic(a.out_dir + "/distortion.csv", distortion_csv(r));
  std::vector<std::string> cages, attacks;
  for (const BenchRow& row : r.rows) {
    if (std::find(cages.begin(), cages.end(), row.cage) == cages.end()) cages.push_back(row.cage);
    if (std::find(attacks.begin(), attacks.end(), row.attack) == attacks.end())
      attacks.push_back(row.attack);
  }
  for (const auto& c : cages)
    for (const auto& at : attacks)
      write_file_atomic(a.out_dir + "/" + c + "_" + at + ".svg", bench_svg(r, c, at));
  out << "wrote " << a.out_dir << "/robustness.csv, distortion.csv and "
      << cages.size() * attacks.size() << " SVG figures (" << r.rows.size() << " rows, "
      << cfg.trials << " trials each)\n";
  // A compact summary: the strongest attack level of each kind, per cage and variant.
  for (const auto& c : cages)
    for (const auto& at : attacks) {
      out << c << " / " << at << ":";
      double hardest = 0;
      bool first = true;
      for (const BenchRow& row : r.rows)
        if (row.cage == c && row.attack == at) {
          double h = at == "quantize" ? -row.strength : row.strength;
          if (first || h > hardest) hardest = h;
          first = false;
        }
      for (const BenchRow& row : r.rows)
        if (row.cage == c && row.attack == at &&
            (at == "quantize" ? -row.strength : row.strength) == hardest) {
          char buf[96];
          std::snprintf(buf, sizeof buf, " %s=%.1f%%", row.variant.c_str(), row.mean_correlation);
          out << buf;
        }
      out << " (at " << (at == "quantize" ? -hardest : hardest) << ")\n";
    }
  return 0;
}

}  // namespace cagemark
