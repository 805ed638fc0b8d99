// `cagemark registry list|export|import`: records out of and into a registry one by one, as the
// same authenticated JSON text that `embed` writes as a sidecar.
#include <cctype>
#include <filesystem>
#include <iomanip>
#include <map>
#include <sstream>

#include "bulk_commands.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "pipeline/verify.h"
#include "registry/registry.h"

namespace cagemark {

namespace fs = std::filesystem;

namespace {

constexpr const char* kIndexName = "registry-index.jsonl";

const std::string& existing(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw UsageError("registry '" + path + "' does not exist");
  return path;
}

nlohmann::json entry_json(const RegistryEntry& e) {
  return {{"id", e.id},
          {"asset", e.asset},
          {"key_id", e.key_id},
          {"message", e.message_hex},
          {"recipient", e.recipient.empty() ? nlohmann::json() : nlohmann::json(e.recipient)},
          {"vertices", e.vertices},
          {"faces", e.faces},
          {"cages", e.cages},
          {"created_at", e.created_at},
          {"output", e.output_path},
          {"output_sha256", e.output_sha256},
          {"input", e.input_path},
          {"input_sha256", e.input_sha256},
          {"record_sha256", e.record_sha256}};
}

std::string file_name_of(const RegistryEntry& e) {
  std::string s = e.asset;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-' && c != '_') c = '_';
  if (s.size() > 80) s = s.substr(s.size() - 80);
  char id[24];
  std::snprintf(id, sizeof id, "%06lld-", static_cast<long long>(e.id));
  return id + s + ".cagemark.json";
}

}  // namespace

int cmd_registry_list(const std::string& path, bool json, std::ostream& out, std::ostream&) {
  Registry reg(existing(path), false);
  const std::vector<RegistryEntry> all = reg.list();
  if (json) {
    nlohmann::json j{{"schema", kRegistryFormat},
                     {"schema_version", kRegistrySchemaVersion},
                     {"registry", path}};
    nlohmann::json list = nlohmann::json::array();
    for (const RegistryEntry& e : all) list.push_back(entry_json(e));
    j["records"] = list;
    out << j.dump(2) << "\n";
    return 0;
  }
  out << std::left << std::setw(7) << "ID" << std::setw(18) << "KEY" << std::setw(18) << "MESSAGE"
      << std::setw(16) << "RECIPIENT" << std::setw(9) << "VERTICES" << std::setw(22) << "CREATED"
      << "ASSET\n";
  for (const RegistryEntry& e : all)
    out << std::left << std::setw(7) << e.id << std::setw(18) << e.key_id << std::setw(18)
        << e.message_hex << std::setw(16) << (e.recipient.empty() ? "-" : e.recipient)
        << std::setw(9) << e.vertices << std::setw(22) << e.created_at << e.asset << "\n";
  out << all.size() << " record" << (all.size() == 1 ? "" : "s") << " in " << path << "\n";
  return 0;
}

int cmd_registry_export(const std::string& path, const std::string& dir, std::ostream& out,
                        std::ostream&) {
  protect_file(path, kInputRole);
  Registry reg(existing(path), false);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw OutputError("cannot create folder '" + dir + "'");
  std::string index;
  const std::vector<RegistryEntry> all = reg.list();
  for (const RegistryEntry& e : all) {
    const std::string name = file_name_of(e);
    write_file_atomic((fs::path(dir) / name).string(), reg.record_text(e.id), FileAccess::Private);
    nlohmann::json line = entry_json(e);
    line["file"] = name;
    index += line.dump() + "\n";
  }
  write_file_atomic((fs::path(dir) / kIndexName).string(), index);
  out << "exported " << all.size() << " record" << (all.size() == 1 ? "" : "s") << " to " << dir
      << " (one .cagemark.json each, plus " << kIndexName << ")\n";
  return 0;
}

int cmd_registry_import(const std::string& path, const std::vector<std::string>& files,
                        const Bytes& key, bool json, std::ostream& out, std::ostream& err,
                        std::shared_ptr<const IdentityKey> signer) {
  for (const std::string& f : files) protect_file(f, kInputRole);
  Registry reg(path, true);
  reg.set_signer(std::move(signer));
  // Asset names and recipients from the export index of each folder, when there is one.
  std::map<std::string, std::map<std::string, nlohmann::json>> indexes;
  auto meta_of = [&](const std::string& file) -> nlohmann::json {
    const fs::path p(file);
    const std::string folder = p.parent_path().string();
    if (!indexes.count(folder)) {
      auto& m = indexes[folder];
      std::error_code ec;
      const fs::path idx = p.parent_path() / kIndexName;
      if (fs::is_regular_file(idx, ec)) {
        std::istringstream lines(read_file(idx.string(), limits().max_file_bytes));
        for (std::string l; std::getline(lines, l);) {
          if (l.empty()) continue;
          try {
            nlohmann::json j = nlohmann::json::parse(l);
            if (!j.is_object() || !j.contains("file") || !j["file"].is_string())
              throw InputError("");
            m[j["file"].get<std::string>()] = j;
          } catch (const std::exception&) {
            throw InputError("'" + idx.string() +
                             "' is not a registry export index (one JSON object per line)");
          }
        }
      }
    }
    auto it = indexes[folder].find(p.filename().string());
    return it == indexes[folder].end() ? nlohmann::json::object() : it->second;
  };
  int code = 0;
  std::size_t added = 0, present = 0;
  nlohmann::json results = nlohmann::json::array();
  for (const std::string& f : files) {
    nlohmann::json r{{"file", f}};
    try {
      const std::string text = read_record_file(f);
      const Record rec = parse_record(text, key);
      const nlohmann::json meta = meta_of(f);
      const std::string asset = meta.contains("asset") && meta["asset"].is_string()
                                    ? meta["asset"].get<std::string>()
                                    : rec.output_path;
      const std::string recipient = meta.contains("recipient") && meta["recipient"].is_string()
                                        ? meta["recipient"].get<std::string>()
                                        : "";
      const std::vector<Positions> marked = marked_positions(rec, key);
      const AddResult a = reg.add(text, rec, asset, recipient, &marked);
      (a.inserted ? added : present)++;
      r["status"] = a.inserted ? "added" : "present";
      r["record_id"] = a.id;
      r["asset"] = asset;
    } catch (const Error& e) {
      r["status"] = "failed";
      r["error"] = {{"kind", exit_code_name(e.code())}, {"message", e.what()}};
      if (!code) code = static_cast<int>(e.code());
      err << "cagemark: " << f << ": " << exit_code_name(e.code()) << " error: " << e.what()
          << "\n";
    }
    results.push_back(r);
  }
  if (added > 0) reg.write_head("");
  if (json)
    out << nlohmann::json{{"registry", path},
                          {"files", results},
                          {"added", added},
                          {"present", present}}
               .dump(2)
        << "\n";
  else
    out << "imported " << added << " record" << (added == 1 ? "" : "s") << " into " << path << " ("
        << present << " already present, " << files.size() - added - present << " failed)\n";
  return code;
}

}  // namespace cagemark
