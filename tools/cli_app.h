#pragma once
/// \file cli_app.h
/// The command line's building blocks (CLI11): each command family adds its subcommands to the
/// app and returns, per subcommand, what runs once its flags are parsed — flags fill an options
/// struct, the action makes one library call and prints its report (commands.h).
#include <CLI/CLI.hpp>
#include <functional>
#include <ostream>
#include <vector>

namespace cagemark::cli {

/// What a subcommand does once parsed: returns the process exit code.
using Action = std::function<int(std::ostream& out, std::ostream& err)>;
struct Command {
  CLI::App* app;
  Action run;
};
using Commands = std::vector<Command>;

void add_mark_commands(CLI::App& app, Commands& commands);   ///< embed, verify (cli_mark.cpp)
void add_attack_command(CLI::App& app, Commands& commands);  ///< attack (cli_attack.cpp)
void add_asset_commands(CLI::App& app,
                        Commands& commands);  ///< subdivide, inspect, distortion, convert
void add_bench_commands(CLI::App& app, Commands& commands);  ///< bench, bench-draco (cli_bench.cpp)
void add_registry_commands(CLI::App& app, Commands& commands);  ///< registry list|export|import
/// keygen, record check, timestamp request|attach, registry check|head, dispute (evidence_cli.cpp;
/// after add_registry_commands)
void add_evidence_commands(CLI::App& app, Commands& commands);

/// --key-file's help, shared by every command that takes a key.
extern const char* const kKeyHelp;

}  // namespace cagemark::cli
