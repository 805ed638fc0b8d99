// `cagemark attack`: one flag per attack of attacks/registry.h, applied in command-line order.
#include <memory>

#include "cli_app.h"
#include "commands.h"

namespace cagemark::cli {

namespace {

struct AttackFlags {
  AttackOptions o;
  bool json = false;
  std::vector<std::pair<CLI::Option*, const AttackSpec*>> flags;  ///< one per attack
};

void add_attack_flags(CLI::App* a, AttackFlags& f) {
  a->add_option("input", f.o.input, "Asset to attack (any supported format; every cage)")
      ->required();
  a->add_option("output", f.o.output, "Attacked asset to write (format from the extension)")
      ->required();
  for (const AttackSpec& s : attack_specs()) {
    const std::string flag = std::string("--") + s.name;
    CLI::Option* opt = nullptr;
    if (s.value == AttackValue::None)
      opt = a->add_flag(flag, s.help);
    else if (s.value == AttackValue::Integer)
      opt = a->add_option(flag, s.help)
                ->check(CLI::Range(static_cast<long long>(s.min), static_cast<long long>(s.max)));
    else
      opt = a->add_option(flag, s.help)->check(CLI::Range(s.min, s.max));
    f.flags.emplace_back(opt, &s);
  }
  a->add_option("--seed", f.o.seed, "Seed of the deterministic attack RNG")->default_val(1);
  a->add_flag("--json", f.json, "Print a JSON summary");
}

/// The chain in command-line order, each attack with its value.
std::vector<AttackStep> chain_of(const CLI::App& a, const AttackFlags& f) {
  std::vector<AttackStep> steps;
  for (const CLI::Option* opt : a.parse_order())
    for (const auto& [flag, spec] : f.flags)
      if (opt == flag)
        steps.push_back({spec->kind, spec->value == AttackValue::None ? 0.0 : flag->as<double>()});
  return steps;
}

}  // namespace

void add_attack_command(CLI::App& app, Commands& commands) {
  auto f = std::make_shared<AttackFlags>();
  CLI::App* a = app.add_subcommand(
      "attack", "Apply attacks to an asset (in command-line order) and write the result");
  add_attack_flags(a, *f);
  commands.push_back({a, [f, a](std::ostream& out, std::ostream& err) {
                        f->o.steps = chain_of(*a, *f);
                        return cmd_attack(f->o, f->json, out, err);
                      }});
}

}  // namespace cagemark::cli
