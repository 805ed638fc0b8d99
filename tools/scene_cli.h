#pragma once
/// \file scene_cli.h
/// Flags of the scene-level search of `verify` (pipeline/scene_verify.h).
namespace CLI {
class App;
}

namespace cagemark {

struct SceneBudget;
void add_scene_budget_options(CLI::App& verify, SceneBudget& budget);

}  // namespace cagemark
