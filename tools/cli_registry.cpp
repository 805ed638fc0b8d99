// `cagemark registry list|export|import`: records out of and into a registry. The registry is
// named as embed and verify name it (--registry DB) or, as before, by the first positional.
#include <memory>

#include "bulk_commands.h"
#include "cli_app.h"
#include "core/error.h"
#include "key.h"

namespace cagemark::cli {

namespace {

struct RegistryFlags {
  std::string registry, key, signing_key;
  std::vector<std::string> args;  ///< positionals: [DB] then the command's own
  bool json = false;

  /// The registry and the remaining positionals; `rest` of them are required (-1: at least one).
  std::pair<std::string, std::vector<std::string>> split(const char* usage, int rest) const {
    std::vector<std::string> a = args;
    std::string db = registry;
    if (db.empty() && !a.empty()) {
      db = a.front();
      a.erase(a.begin());
    }
    if (db.empty() || (rest >= 0 && a.size() != static_cast<std::size_t>(rest)) ||
        (rest < 0 && a.empty()))
      throw UsageError(std::string("usage: ") + usage);
    return {db, a};
  }
};

CLI::App* add_registry_subcommand(CLI::App* registry, const char* name, const char* help,
                                  const char* positionals, RegistryFlags& f) {
  CLI::App* c = registry->add_subcommand(name, help);
  c->add_option("--registry", f.registry, "Registry file (SQLite; or the first positional)");
  c->add_option("args", f.args, positionals);
  return c;
}

}  // namespace

void add_registry_commands(CLI::App& app, Commands& commands) {
  auto f = std::make_shared<RegistryFlags>();
  CLI::App* registry = app.add_subcommand(
      "registry", "Records in a registry: list, export as sidecar JSON files, import");
  registry->require_subcommand(1);

  CLI::App* list = add_registry_subcommand(
      registry, "list", "List the records (id, key, message, recipient, asset)", "[DB]", *f);
  list->add_flag("--json", f->json, "Print JSON");
  commands.push_back({list, [f](std::ostream& out, std::ostream& err) {
                        const auto [db, rest] =
                            f->split("cagemark registry list DB | --registry DB", 0);
                        return cmd_registry_list(db, f->json, out, err);
                      }});

  CLI::App* exp = add_registry_subcommand(
      registry, "export",
      "Write every record as DIR/<id>-<asset>.cagemark.json plus registry-index.jsonl", "[DB] DIR",
      *f);
  commands.push_back({exp, [f](std::ostream& out, std::ostream& err) {
                        const auto [db, rest] =
                            f->split("cagemark registry export DB DIR | --registry DB DIR", 1);
                        return cmd_registry_export(db, rest[0], out, err);
                      }});

  CLI::App* imp = add_registry_subcommand(
      registry, "import", "Authenticate record files and add them (created when missing)",
      "[DB] FILES...", *f);
  imp->add_option("--key-file", f->key, kKeyHelp);
  imp->add_option(
      "--signing-key", f->signing_key,
      "Ed25519 private key that signs the imported rows (needed when the registry is signed)");
  imp->add_flag("--json", f->json, "Print JSON");
  commands.push_back(
      {imp, [f](std::ostream& out, std::ostream& err) {
         const auto [db, files] =
             f->split("cagemark registry import DB FILES... | --registry DB FILES...", -1);
         std::shared_ptr<const IdentityKey> signer;
         if (!f->signing_key.empty())
           signer = std::make_shared<IdentityKey>(IdentityKey::load_private(f->signing_key));
         return cmd_registry_import(db, files, load_key(f->key, err), f->json, out, err, signer);
       }});
}

}  // namespace cagemark::cli
