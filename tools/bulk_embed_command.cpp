// `cagemark embed` on a folder (or one file into a registry): flags -> BatchEmbedOptions ->
// run_batch_embed -> per-file lines, a summary and the exit code of the first failure.
#include <filesystem>
#include <iostream>

#include "bulk_commands.h"
#include "core/file_io.h"
#include "progress.h"
#include "registry/registry.h"

namespace cagemark {

namespace fs = std::filesystem;

bool embed_is_bulk(const std::string& input, const BulkEmbedArgs& a) {
  std::error_code ec;
  return fs::is_directory(input, ec) || !a.registry.empty() || !a.files_from.empty() ||
         !a.messages_csv.empty() || !a.recipient.empty() || a.jsonl;
}

namespace {

/// One file with --registry: the ordinary single embed, then its record into the registry (the
/// marked files are removed again if that fails: never a mark without its record).
int embed_one_registered(const BulkEmbedArgs& a, EmbedOptions eo, const std::string& message,
                         bool json, std::ostream& out) {
  if (a.registry.empty())
    throw UsageError("--files-from, --messages and --jsonl need an input folder");
  std::string recipient = a.recipient;
  if (!message.empty())
    eo.message = parse_message(message, eo.watermark.bits);
  else if (!recipient.empty())
    eo.message = recipient_message(eo.key, recipient, eo.watermark.bits);
  else
    throw UsageError("embed needs --message M or --recipient ID");
  Registry reg(a.registry, true);
  reg.set_signer(eo.evidence.signer);
  const EmbedReport r = embed_file(eo);
  const std::string text = read_file(r.record);
  AddResult added;
  try {
    added = reg.add(text, parse_record(text, eo.key), eo.output, recipient, &r.marked);
  } catch (...) {
    for (const std::string& p : r.files) std::remove(p.c_str());
    std::remove(r.record.c_str());
    throw;
  }
  if (added.inserted) reg.write_head(eo.evidence.tsa_url);
  if (!a.sidecars && eo.record.empty()) std::remove(r.record.c_str());
  if (json) {
    nlohmann::json j = r.to_json();
    j["registry"] = {{"path", a.registry}, {"record_id", added.id}, {"inserted", added.inserted}};
    out << j.dump(2) << "\n";
  } else {
    out << "marked " << eo.input << " -> " << eo.output << " (message " << bits_to_hex(eo.message)
        << (recipient.empty() ? "" : ", recipient " + recipient) << "), record " << added.id
        << " in " << a.registry << "\n";
  }
  return 0;
}

}  // namespace

int cmd_embed_bulk(const BulkEmbedArgs& a, const EmbedOptions& eo, const std::string& message,
                   bool json, std::ostream& out, std::ostream& err) {
  std::error_code ec;
  if (!fs::is_directory(eo.input, ec)) {
    if (!fs::exists(eo.input, ec))
      throw InputError("cannot read '" + eo.input + "': no such file or folder");
    return embed_one_registered(a, eo, message, json, out);
  }
  if (!eo.record.empty())
    throw UsageError(
        "--record names one record file; a folder batch writes one per asset (--sidecars) or a "
        "--registry");
  BatchEmbedOptions o;
  o.input_root = eo.input;
  o.output_root = eo.output;
  o.registry = a.registry;
  o.sidecars = a.sidecars;
  o.embed = eo;
  o.message = message;
  o.recipient = a.recipient;
  protect_file(a.messages_csv, kInputRole);
  protect_file(a.files_from, kInputRole);
  if (!a.messages_csv.empty()) o.messages = parse_messages_csv(read_file(a.messages_csv));
  if (!a.files_from.empty()) o.files_from = read_path_list(a.files_from, std::cin);
  o.fail_on_marked = a.fail_on_marked;
  o.check_marks = !a.no_mark_check;
  o.copy_other = !a.no_copy;
  o.copy_links = a.copy_links;
  o.jobs = a.jobs;
  ProgressBar bar(err, "embed");
  const BatchEmbedResult r =
      run_batch_embed(o, [&](std::size_t done, std::size_t total) { bar.update(done, total); });
  if (json) {
    out << r.to_json().dump(2) << "\n";
  } else if (a.jsonl) {
    for (const BatchFile& f : r.files) out << f.to_json().dump() << "\n";
  } else {
    for (const BatchFile& f : r.files) {
      out << f.status << "  " << f.relative;
      if (!f.message_hex.empty() && f.status == "marked")
        out << "  message " << f.message_hex
            << (f.recipient.empty() ? "" : " (" + f.recipient + ")");
      if (f.record_id) out << "  record " << f.record_id;
      if (!f.detail.empty() && f.status != "copied") out << "\n    " << f.detail;
      out << "\n";
    }
  }
  std::string counts;
  for (const auto& [status, n] : r.counts)
    counts += (counts.empty() ? "" : ", ") + std::to_string(n) + " " + status;
  err << "cagemark embed: " << r.files.size() << " files (" << counts << ") in " << r.elapsed_s
      << " s" << (r.failed() ? "; some files FAILED" : "") << "\n";
  return r.exit_code();
}

}  // namespace cagemark
