// `cagemark verify` over many suspects: flags -> BulkVerifyOptions -> run_bulk_verify, with the
// results streamed as a table or JSON lines (or gathered into one JSON document / HTML report).
#include <ctime>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "bulk/report_html.h"
#include "bulk_commands.h"
#include "core/file_io.h"
#include "progress.h"

namespace cagemark {

namespace fs = std::filesystem;

bool verify_is_bulk(const BulkVerifyArgs& a) {
  std::error_code ec;
  bool dir = false;
  for (const std::string& p : a.paths) dir = dir || fs::is_directory(p, ec);
  return a.paths.size() != 1 || dir || !a.files_from.empty() || !a.registry.empty() || a.jsonl ||
         !a.report.empty() || !a.shard.empty();
}

namespace {

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

std::string cell(std::string s, std::size_t w) {
  if (s.size() > w) s = s.substr(0, w - 1) + "~";
  return s + std::string(w - s.size() + 2, ' ');
}

void table_row(std::ostream& out, const SuspectResult& r) {
  const Identification& id = r.id;
  std::string verdict = r.failed ? "ERROR" : id.detected ? "DETECTED" : "not detected";
  out << cell(verdict, 12) << cell(r.failed ? "-" : sci(id.false_alarm_probability), 9)
      << cell(id.detected ? id.asset : "-", 28)
      << cell(id.detected && !id.recipient.empty() ? id.recipient : "-", 14)
      << cell(id.detected ? bits_to_hex(id.verdict.extraction.decoded) : "-", 16) << r.suspect
      << "\n";
  if (r.failed) out << "    " << exit_code_name(r.error_code) << " error: " << r.error << "\n";
  for (const Colluder& c : id.collusion.named)
    out << "    colluder: "
        << (c.recipient.empty() ? "record " + std::to_string(c.record_id) : c.recipient) << " ("
        << (c.asset.empty() ? "" : c.asset + ", ") << "message " << c.message_hex
        << ", false-alarm probability " << sci(c.false_alarm_probability) << ")\n";
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", &tm);
  return buf;
}

}  // namespace

int cmd_verify_bulk(const BulkVerifyArgs& a, const VerifyOptions& vo, bool json, std::ostream& out,
                    std::ostream& err) {
  if (json && a.jsonl)
    throw UsageError("--json and --jsonl are exclusive: one document, or one line per suspect");
  std::vector<std::string> paths = a.paths;
  if (!a.files_from.empty())
    for (const std::string& p : read_path_list(a.files_from, std::cin)) paths.push_back(p);
  if (paths.empty())
    throw UsageError("verify needs suspects: paths, folders or --files-from FILE|-");
  BulkVerifyOptions o;
  o.suspects = expand_suspects(paths);
  if (!a.shard.empty()) o.suspects = select_shard(o.suspects, parse_shard(a.shard));
  if (!a.registry.empty() && !vo.record.empty())
    throw UsageError("give --registry or --record, not both");
  if (a.registry.empty() && vo.record.empty())
    throw UsageError("verify needs --record PATH or --registry REG");
  o.registry = a.registry;
  if (!vo.record.empty()) o.records = {vo.record};
  o.identify.key = vo.key;
  o.identify.threshold = vo.threshold;
  o.identify.align = vo.align;
  o.identify.spectral = vo.spectral;
  o.identify.max_groups = a.max_candidates;
  o.identify.exhaustive = a.exhaustive;
  o.jobs = a.jobs;
  o.public_key = vo.public_key;
  o.tsa_certs = vo.tsa_certs;
  if (!a.report.empty()) o.evidence_dir = report_files_dir(a.report);
  // The report may not replace the key or an input: refused now, not after all the work.
  for (const std::string& p : o.suspects) protect_file(p, kInputRole);
  for (const std::string& p : o.records) protect_file(p, kInputRole);
  protect_file(o.registry, kInputRole);
  if (!a.report.empty()) check_output_path(a.report);

  std::vector<SuspectResult> rows;
  const bool keep = json || !a.report.empty();
  const bool table = !json && !a.jsonl;
  if (table)
    out << cell("VERDICT", 12) << cell("FAP", 9) << cell("ASSET", 28) << cell("RECIPIENT", 14)
        << cell("MESSAGE", 16) << "SUSPECT\n";
  ProgressBar bar(err, "verify");
  const BulkVerifySummary s = run_bulk_verify(
      o,
      [&](const SuspectResult& r) {
        if (a.jsonl) out << r.to_json(vo.threshold).dump() << "\n" << std::flush;
        if (table) table_row(out, r);
        if (keep) rows.push_back(r);
      },
      [&](std::size_t done, std::size_t total, const BulkVerifySummary& now) {
        bar.update(
            done, total,
            std::to_string(now.detected) + " detected, " + std::to_string(now.errors) + " errors");
      });
  const std::string refs = !a.registry.empty() ? "registry " + a.registry + " (" +
                                                     std::to_string(s.records) + " records)"
                                               : "record " + vo.record;
  if (json) {
    nlohmann::json j{{"schema", "cagemark-verify-bulk"},
                     {"schema_version", 1},
                     {"threshold", vo.threshold},
                     {"references", refs},
                     {"summary", s.to_json()}};
    nlohmann::json list = nlohmann::json::array();
    for (const SuspectResult& r : rows) list.push_back(r.to_json(vo.threshold));
    j["suspects"] = list;
    out << j.dump(2) << "\n";
  }
  if (!a.report.empty()) {
    write_file_atomic(a.report, report_html(rows, s, {refs, vo.threshold, utc_now()}));
  }
  std::ostringstream line;
  line << "cagemark verify: " << s.suspects << " suspects, " << s.detected << " detected, "
       << s.not_detected << " not detected, " << s.errors << " unreadable; " << s.records
       << " records; " << std::setprecision(3) << s.elapsed_s << " s";
  if (!a.shard.empty()) line << " (shard " << a.shard << ")";
  if (!a.report.empty()) line << "; report " << a.report;
  (table ? out : err) << line.str() << "\n";
  return bulk_exit_code(s);
}

}  // namespace cagemark
