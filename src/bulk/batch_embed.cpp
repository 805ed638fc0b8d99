#include "bulk/batch_embed.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <set>

#include "bulk/identify.h"
#include "core/clock.h"
#include "core/file_io.h"
#include "registry/registry.h"

namespace cagemark {

namespace fs = std::filesystem;

namespace {

struct Failure {
  ExitCode code;
  std::string message;
};

/// The message of one asset: its --messages row (a message, or a recipient to derive it from),
/// else --recipient, else --message.
Bits message_for(const BatchEmbedOptions& o, const std::string& rel, std::string& recipient) {
  const std::size_t k = o.embed.watermark.bits;
  auto it = o.messages.find(rel);
  if (it != o.messages.end()) {
    recipient = it->second.recipient;
    if (!it->second.message.empty()) return parse_message(it->second.message, k);
    return recipient_message(o.embed.key, recipient, k);
  }
  if (!o.recipient.empty()) {
    recipient = o.recipient;
    return recipient_message(o.embed.key, recipient, k);
  }
  if (!o.message.empty()) return parse_message(o.message, k);
  throw UsageError("no message for '" + rel +
                   "': it is not in --messages and neither --message nor --recipient is given");
}

void copy_verbatim(const std::string& from, const std::string& to) {
  std::error_code ec;
  fs::create_directories(fs::path(to).parent_path(), ec);
  if (same_file(from, to)) return;
  write_file_atomic(to, read_file(from));
}

/// Whether some mesh of `b` has other positions than the same mesh of `a` (the marked output of
/// an asset whose positions live in a sibling file: the hash of the main file cannot tell).
bool positions_differ(const std::string& a, const std::string& b) {
  try {
    const std::unique_ptr<Asset> x = read_asset(a), y = read_asset(b);
    if (x->meshes.size() != y->meshes.size()) return true;
    for (std::size_t i = 0; i < x->meshes.size(); ++i) {
      const Positions& p = x->meshes[i].cage.positions;
      const Positions& q = y->meshes[i].cage.positions;
      if (p.rows() != q.rows() || p != q) return true;
    }
    return false;
  } catch (const Error&) {
    return false;  // an unreadable output is not up to date
  }
}

/// Whether a walked entry is read at all; when not, `f` says why (see batch_embed.h).
bool admitted(const BatchEmbedOptions& o, const TreeFile& t, BatchFile& f) {
  const std::string in = (fs::path(o.input_root) / t.relative).string();
  f.output = (fs::path(o.output_root) / t.relative).string();
  auto refuse = [&](const std::string& why) {
    f.status = "refused";
    f.error = ExitCode::Input;
    f.detail = why;
    return false;
  };
  auto skip = [&](const std::string& why) {
    f.status = "skipped";
    f.detail = why;
    return false;
  };
  switch (t.kind) {
    case TreeFile::Kind::LinkOutside:
      return refuse("a symbolic link to '" + t.target +
                    "', outside the input folder; not read or copied");
    case TreeFile::Kind::LinkFolder:
      return skip("a symbolic link to a folder; folders are not followed, nothing copied");
    case TreeFile::Kind::NotAFile:
      return skip("not a regular file (FIFO, socket or device); not read or copied");
    case TreeFile::Kind::LinkInside:
      if (!o.copy_links)
        return skip("a symbolic link to '" + t.target +
                    "' inside the input folder; not copied "
                    "(pass --copy-links to copy what it points to)");
      break;
    case TreeFile::Kind::File:
      break;
  }
  if (protected_role(in) == kKeyFileRole)
    return refuse("this is the key file (or a link to it); cagemark never copies or marks its key");
  return true;
}

class Batch {
 public:
  explicit Batch(const BatchEmbedOptions& o) : o_(o), key_id_(key_id(o.embed.key)) {
    if (!o.registry.empty()) {
      registry_ = std::make_unique<Registry>(o.registry, true);
      registry_->set_signer(o.embed.evidence.signer);
      if (o.check_marks) {
        IdentifyOptions io;
        io.key = o.embed.key;
        io.spectral = o.embed.spectral;
        identifier_ = std::make_unique<Identifier>(*registry_, io);
      }
    }
  }

  /// A signed head over the log (timestamped with the embed's --tsa-url) once the batch is in.
  void finish() {
    if (registry_) registry_->write_head(o_.embed.evidence.tsa_url);
  }

  void asset(BatchFile& f) {
    const std::string in = (fs::path(o_.input_root) / f.relative).string();
    f.output = (fs::path(o_.output_root) / f.relative).string();
    const Bits message = message_for(o_, f.relative, f.recipient);
    f.message_hex = bits_to_hex(message);
    const std::string sha_in = to_hex(sha256(read_file(in)));
    if (registry_ && marked_output(f, in, sha_in)) return;
    if (registry_ && up_to_date(f, in, sha_in)) return;
    if (identifier_ && carries_mark(f, in, sha_in)) return;

    std::error_code ec;
    fs::create_directories(fs::path(f.output).parent_path(), ec);
    EmbedOptions eo = o_.embed;
    eo.input = in;
    eo.output = f.output;
    eo.record.clear();
    eo.message = message;
    const EmbedReport report = embed_file(eo);
    for (const std::string& p : report.files)
      if (p != report.record) f.owned.push_back(p);
    // embed_file wrote the record sidecar; the registry takes its exact text (MAC included).
    const std::string text = read_file(report.record);
    if (registry_) {
      try {
        const Record rec = parse_record(text, o_.embed.key);
        f.record_id = registry_->add(text, rec, f.relative, f.recipient, &report.marked).id;
      } catch (...) {
        for (const std::string& p : report.files) std::remove(p.c_str());
        std::remove(report.record.c_str());
        throw;
      }
    }
    if (!o_.sidecars) std::remove(report.record.c_str());
    f.status = "marked";
    for (const auto& sk : report.skipped)
      f.detail += std::string(f.detail.empty() ? "" : "; ") + "skipped " +
                  sk["label"].get<std::string>() +
                  " (left unmarked): " + sk["detail"].get<std::string>();
  }

 private:
  /// Step 1 of batch_embed.h: the input is a recorded output.
  bool marked_output(BatchFile& f, const std::string& in, const std::string& sha_in) {
    const auto outputs = registry_->find_by_output_sha256(key_id_, sha_in);
    if (outputs.empty()) return false;
    f.record_id = outputs[0].id;
    return refuse_or_copy(f, in,
                          "identical to the marked output of record " +
                              std::to_string(outputs[0].id) + " ('" + outputs[0].asset +
                              "', message " + outputs[0].message_hex + ")");
  }

  /// Step 3: the input carries a mark of a recorded asset (converted, re-exported, attacked).
  bool carries_mark(BatchFile& f, const std::string& in, const std::string& sha_in) {
    const std::unique_ptr<Asset> a = read_asset(in);
    const Identification id = identifier_->identify(*a, sha_in);
    if (!id.detected) return false;
    char p[32];
    std::snprintf(p, sizeof p, "%.3g", id.false_alarm_probability);
    f.record_id = id.record_id;
    return refuse_or_copy(f, in,
                          "carries the mark of record " + std::to_string(id.record_id) + " ('" +
                              id.asset + "', message " +
                              bits_to_hex(id.verdict.extraction.decoded) +
                              ", false-alarm probability " + p + ")");
  }

  bool refuse_or_copy(BatchFile& f, const std::string& in, const std::string& why) {
    if (o_.fail_on_marked) {
      f.status = "refused";
      f.error = ExitCode::Input;
      f.detail = "already marked: " + why + " (--fail-on-marked)";
    } else {
      copy_verbatim(in, f.output);
      f.status = "already-marked";
      f.detail = why + "; copied unchanged";
    }
    return true;
  }

  /// Step 2: the same input, message and asset path were marked before and the output is intact.
  /// The record hashes the output file itself; the sibling files its marking wrote (a glTF's
  /// .bin holds the marked positions) must exist too, and are then left alone (`owned`: the copy
  /// of the tree's other files must not put the unmarked originals back over them).
  bool up_to_date(BatchFile& f, const std::string& in, const std::string& sha_in) {
    std::vector<std::string> side;
    bool side_known = false;
    for (const RegistryEntry& e : registry_->find_by_input_sha256(key_id_, sha_in)) {
      if (e.asset != f.relative || e.message_hex != f.message_hex) continue;
      std::error_code ec;
      if (!fs::is_regular_file(f.output, ec)) continue;
      if (to_hex(sha256(read_file(f.output))) != e.output_sha256) continue;
      if (!side_known) {
        // The files this asset is written as (positions unchanged: only the paths are used).
        const std::unique_ptr<Asset> a = read_asset(in);
        for (const WrittenFile& w :
             a->write(f.output, std::vector<Positions>(a->meshes.size()), o_.embed.write))
          side.push_back(w.path);
        side_known = true;
      }
      bool all = true;
      for (const std::string& p : side) all = all && fs::is_regular_file(p, ec);
      if (!all) continue;
      if (side.size() > 1 && !positions_differ(in, f.output))
        continue;  // e.g. an original .bin put back
      f.owned = side;
      f.status = "up-to-date";
      f.record_id = e.id;
      f.detail = "record " + std::to_string(e.id) + " already holds this asset and message";
      return true;
    }
    return false;
  }

  const BatchEmbedOptions& o_;
  std::string key_id_;
  std::unique_ptr<Registry> registry_;
  std::unique_ptr<Identifier> identifier_;
};

}  // namespace

nlohmann::json BatchFile::to_json() const {
  nlohmann::json j{
      {"file", relative}, {"output", output}, {"status", status}, {"time_ms", time_ms}};
  if (!detail.empty()) j["detail"] = detail;
  if (!message_hex.empty()) j["message"] = message_hex;
  if (!recipient.empty()) j["recipient"] = recipient;
  if (record_id) j["record_id"] = record_id;
  if (status == "failed" || status == "refused")
    j["error"] = {{"kind", exit_code_name(error)}, {"message", detail}};
  return j;
}

bool BatchEmbedResult::failed() const { return exit_code() != 0; }

int BatchEmbedResult::exit_code() const {
  for (const BatchFile& f : files)
    if (f.status == "failed" || f.status == "refused") return static_cast<int>(f.error);
  return 0;
}

nlohmann::json BatchEmbedResult::to_json() const {
  nlohmann::json j{{"schema", "cagemark-embed-batch"}, {"schema_version", 1}};
  nlohmann::json fj = nlohmann::json::array();
  for (const BatchFile& f : files) fj.push_back(f.to_json());
  j["files"] = fj;
  j["summary"] = {{"files", files.size()},
                  {"counts", counts},
                  {"elapsed_s", elapsed_s},
                  {"exit_code", exit_code()}};
  return j;
}

BatchEmbedResult run_batch_embed(const BatchEmbedOptions& o, const BatchProgress& progress) {
  const auto t_start = Clock::now();
  if (o.embed.key.empty()) throw UsageError("no key: set CAGEMARK_KEY or pass --key-file");
  if (o.output_root.empty()) throw UsageError("batch embed needs an output folder");
  if (o.registry.empty() && !o.sidecars)
    throw UsageError(
        "batch embed needs --registry REG (or --sidecars) so that every mark has its record");
  if (o.message.empty() && o.recipient.empty() && o.messages.empty())
    throw UsageError("batch embed needs --message, --messages CSV or --recipient ID");
  std::error_code ec;
  if (same_file(o.input_root, o.output_root))
    throw UsageError("output folder '" + o.output_root +
                     "' is the input folder; cagemark never overwrites its input");
  const std::vector<TreeFile> tree = o.files_from.empty()
                                         ? walk_tree(o.input_root, o.output_root)
                                         : listed_files(o.input_root, o.files_from);
  // Every file of the tree is an input: no output (nor the registry) may be one, or a link to one.
  for (const TreeFile& t : tree)
    if (t.kind == TreeFile::Kind::File)
      protect_file((fs::path(o.input_root) / t.relative).string(), kInputRole);
  fs::create_directories(o.output_root, ec);
  if (!fs::is_directory(o.output_root, ec))
    throw OutputError("cannot create output folder '" + o.output_root + "'");
  Batch batch(o);

  BatchEmbedResult result;
  result.files.resize(tree.size());
  std::mutex progress_mutex;
  std::size_t done = 0;
  auto done_one = [&](BatchFile& f, Clock::time_point t0) {
    f.time_ms = ms_since(t0);
    std::lock_guard<std::mutex> lock(progress_mutex);
    ++done;
    if (progress) progress(done, tree.size());
  };
  auto run_one = [&](std::size_t i) {
    BatchFile& f = result.files[i];
    f.relative = tree[i].relative;
    const auto t0 = Clock::now();
    try {
      if (!admitted(o, tree[i], f)) return done_one(f, t0);  // skipped or refused, with the reason
      if (tree[i].asset) {
        batch.asset(f);
      } else {
        f.output = (fs::path(o.output_root) / f.relative).string();
        if (o.copy_other) {
          copy_verbatim((fs::path(o.input_root) / f.relative).string(), f.output);
          f.status = "copied";
        } else {
          f.status = "unsupported";
          f.detail = "not an asset format cagemark reads; not copied (--no-copy)";
        }
      }
    } catch (const Error& e) {
      f.status = "failed";
      f.error = e.code();
      f.detail = e.what();
    } catch (const std::exception& e) {
      f.status = "failed";
      f.error = ExitCode::Internal;
      f.detail = e.what();
    }
    done_one(f, t0);
  };
  // Assets first, then the other files, except those an asset's marking wrote or keeps (a
  // marked glTF's own .bin): a verbatim copy of the original must never replace them, in this
  // run or in a re-run that finds the asset up to date.
  std::vector<std::size_t> assets, others;
  for (std::size_t i = 0; i < tree.size(); ++i) (tree[i].asset ? assets : others).push_back(i);
  tbb::task_arena arena(o.jobs > 0 ? o.jobs : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, assets.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t k = r.begin(); k != r.end(); ++k) run_one(assets[k]);
                      });
  });
  std::set<std::string> owned;
  for (std::size_t i : assets)
    for (const std::string& p : result.files[i].owned)
      owned.insert(fs::weakly_canonical(p, ec).string());
  // The buffers and textures of an asset that failed are not copied without it (unless an asset
  // that did not fail refers to them too): a .bin without its .gltf is of no use downstream.
  std::map<std::string, std::string> orphaned;  // canonical input path -> the failed asset
  std::set<std::string> needed;
  for (std::size_t i : assets) {
    const bool failed = result.files[i].status == "failed";
    for (const std::string& p :
         asset_references((fs::path(o.input_root) / tree[i].relative).string())) {
      const std::string c = fs::weakly_canonical(p, ec).string();
      if (failed)
        orphaned.emplace(c, tree[i].relative);
      else
        needed.insert(c);
    }
  }
  for (std::size_t i : others) {
    const std::string out = (fs::path(o.output_root) / tree[i].relative).string();
    const std::string in =
        fs::weakly_canonical(fs::path(o.input_root) / tree[i].relative, ec).string();
    if (const auto it = orphaned.find(in); it != orphaned.end() && !needed.count(in)) {
      BatchFile& f = result.files[i];
      f.relative = tree[i].relative;
      f.output = out;
      f.status = "withheld";
      f.detail = "a file of '" + it->second + "', which failed; not copied without it";
      std::lock_guard<std::mutex> lock(progress_mutex);
      ++done;
      if (progress) progress(done, tree.size());
      continue;
    }
    if (owned.count(fs::weakly_canonical(out, ec).string())) {
      BatchFile& f = result.files[i];
      f.relative = tree[i].relative;
      f.output = out;
      f.status = "kept";
      f.detail =
          "written with a marked asset (a file it references, e.g. its buffer); the original is "
          "not copied over it";
      std::lock_guard<std::mutex> lock(progress_mutex);
      ++done;
      if (progress) progress(done, tree.size());
      continue;
    }
    run_one(i);
  }
  for (const BatchFile& f : result.files) ++result.counts[f.status];
  if (result.counts["marked"] > 0) batch.finish();
  result.elapsed_s = ms_since(t_start) / 1000;
  return result;
}

}  // namespace cagemark
