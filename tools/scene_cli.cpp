#include "scene_cli.h"

#include <CLI/CLI.hpp>

#include "pipeline/verify.h"

namespace cagemark {

void add_scene_budget_options(CLI::App& verify, SceneBudget& b) {
  verify
      .add_option("--max-synchronisations", b.max_synchronisations,
                  "Per recorded cage: suspect meshes or pieces synchronised at most (each may take "
                  "seconds; "
                  "candidates are tried nearest shape signature first, and only those whose "
                  "signature matches a "
                  "level of the cage)")
      ->default_val(b.max_synchronisations)
      ->check(CLI::Range(0, 1000));
  verify
      .add_option("--time-limit", b.time_limit_s,
                  "Wall-clock limit in seconds (0 = none): once passed, no further candidate "
                  "(whole mesh, assembly of pieces, synchronisation) is tried and each cage's "
                  "verdict says so in `budget`; the one running finishes (seconds at most)")
      ->default_val(b.time_limit_s)
      ->check(CLI::Range(0.0, 1e6));
}

}  // namespace cagemark
