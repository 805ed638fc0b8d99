// `cagemark`'s command line: the app, its help, and the dispatch to the command families
// (tools/cli_*.cpp). Errors become the documented exit codes here and nowhere else.
#include "cli.h"

#include <algorithm>
#include <new>
#include <optional>
#include <sstream>

#include "cli_app.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "core/version.h"
#include "limit_options.h"

namespace cagemark {

namespace {

const char* kExitCodes =
    "Exit codes: 0 success (verify: mark detected; embed: marked, meshes that cannot carry the\n"
    "mark listed as skipped), 1 verify: no mark detected, 2 usage error (also: an output that is\n"
    "the key file or an input), 3 bad input file or cage, 4 record refused: not made with this "
    "key,\n"
    "or tampered (also: malformed, of a newer version), 5 cage too small for the payload or\n"
    "self-check failed (embed --require-all: some mesh cannot carry the mark), 6 output could not\n"
    "be written, 7 internal error.\n"
    "Records (and new registries) are written 0600 (owner only; the umask may narrow it), other\n"
    "outputs 0666 minus the umask.";

const char* kFooter =
    "Formats (by extension, or by magic bytes when the extension lies): glTF 2.0 .gltf/.glb\n"
    "(also KHR_draco_mesh_compression, KHR_mesh_quantization, FB_ngon_encoding), Draco .drc,\n"
    "OBJ (with OpenSubdiv `t crease/corner/hole` tags), OFF, PLY, USD (.usda, crate "
    ".usdc/.usd,\n.usdz, layer stacks).\n"
    "The key comes from --key-file PATH or the CAGEMARK_KEY environment variable, never argv.\n"
    "The limit flags (--max-*) bound hostile input for every command: give them before or after\n"
    "the command. CAGEMARK_HEAP=default runs with the C library's allocator defaults (by default\n"
    "freed memory is kept and the heap asks for transparent huge pages: faster, the same "
    "output).\n\n"
    "Typical use:\n"
    "  cagemark embed asset.glb marked.glb --message ACME --key-file my.key   # + "
    "marked.glb.cagemark.json\n"
    "  cagemark verify suspect.glb --record marked.glb.cagemark.json --key-file my.key\n"
    "  cagemark embed assets/ out/ --registry reg.db --recipient studio-7 --key-file my.key\n"
    "  cagemark verify suspects/ --registry reg.db --key-file my.key --jsonl --jobs 2\n\n"
    "Run `cagemark COMMAND --help` for each command's flags and defaults.";

std::string description() {
  return "cagemark " + std::string(tool_version()) +
         " — robust, invisible ownership watermarks in subdivision-surface control cages\n"
         "(Lavoué, Denis, Dupont: Subdivision surface watermarking, Computers & Graphics 2007).\n"
         "Embed a mark, keep the private reference record, verify suspects later.\n" +
         std::string(kExitCodes);
}

/// "unknown command 'x'" for a first word that names no command (CLI11 would only say that a
/// subcommand is required).
void check_command_name(CLI::App& app, const std::vector<std::string>& args) {
  if (args.size() < 2 || args[1].empty() || args[1][0] == '-') return;
  std::string names;
  for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name().empty()) continue;  // an option group
    if (sub->get_name() == args[1]) return;
    names += (names.empty() ? "" : ", ") + sub->get_name();
  }
  throw UsageError("unknown command '" + args[1] + "'; the commands are " + names);
}

/// Parses; returns an exit code when parsing already answered (help, version, usage error).
std::optional<int> parse(CLI::App& app, const std::vector<std::string>& args, std::ostream& out,
                         std::ostream& err) {
  std::vector<std::string> rev(args.rbegin(), args.rend() - (args.empty() ? 0 : 1));
  try {
    check_command_name(app, args);
    app.parse(rev);
  } catch (const CLI::CallForVersion&) {
    out << "cagemark " << tool_version() << "\n";
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    out << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::CallForHelp&) {
    const CLI::App* shown = &app;  // the deepest command named: `cagemark registry list --help`
    while (!shown->get_subcommands().empty()) shown = shown->get_subcommands().front();
    out << shown->help();
    return 0;
  } catch (const CLI::ParseError& e) {
    err << "cagemark: " << e.what() << "\nRun `cagemark --help` or `cagemark COMMAND --help`.\n";
    return static_cast<int>(ExitCode::Usage);
  } catch (const UsageError& e) {
    err << "cagemark: " << e.what() << "\nRun `cagemark --help`.\n";
    return static_cast<int>(ExitCode::Usage);
  }
  return std::nullopt;
}

int run_action(const cli::Commands& commands, const Limits& lim, std::ostream& out,
               std::ostream& err) {
  try {
    const ScopedLimits scoped_limits(lim);  // for this run only
    const FileProtection protection;        // the key file and the inputs: never an output
    for (const cli::Command& c : commands)
      if (c.app->parsed()) return c.run(out, err);
  } catch (const Error& e) {
    err << "cagemark: " << exit_code_name(e.code()) << " error: " << e.what() << "\n";
    return static_cast<int>(e.code());
  } catch (const std::bad_alloc&) {
    err << "cagemark: internal error: out of memory\n";
    return static_cast<int>(ExitCode::Internal);
  } catch (const std::exception& e) {
    err << "cagemark: internal error: " << e.what() << "\n";
    return static_cast<int>(ExitCode::Internal);
  }
  return static_cast<int>(ExitCode::Usage);
}

}  // namespace

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CLI::App app{description(), "cagemark"};
  app.require_subcommand(1);
  app.fallthrough();  // the limit flags below belong to the app; commands hand them up
  app.set_version_flag("--version", std::string(tool_version()));
  cli::Commands commands;
  cli::add_mark_commands(app, commands);
  cli::add_attack_command(app, commands);
  cli::add_asset_commands(app, commands);
  cli::add_bench_commands(app, commands);
  cli::add_registry_commands(app, commands);
  cli::add_evidence_commands(app, commands);
  app.footer(kFooter);  // after the commands: they would inherit it
  Limits lim = limits();
  add_limit_options(app, lim);
  if (const std::optional<int> answered = parse(app, args, out, err)) return *answered;
  return run_action(commands, lim, out, err);
}

}  // namespace cagemark
