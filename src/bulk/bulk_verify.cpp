#include "bulk/bulk_verify.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>

#include "core/clock.h"
#include "core/error.h"
#include "core/file_io.h"

namespace cagemark {

namespace fs = std::filesystem;

namespace {

nlohmann::json or_null(const std::string& s) {
  return s.empty() ? nlohmann::json() : nlohmann::json(s);
}

/// Writes the evidence of a detected suspect: <dir>/<index>.svg and .glb.
EvidenceFiles write_evidence(const SuspectResult& r, const std::string& dir) {
  EvidenceFiles e;
  try {
    const DistanceField f = distance_field(r.id.reference->cage.original, r.id.fitted);
    char stem[32];
    std::snprintf(stem, sizeof stem, "%06zu", r.index);
    const fs::path d(dir);
    const std::string title = fs::path(r.suspect).filename().string() + " vs " + r.id.asset;
    write_file_atomic((d / (std::string(stem) + ".svg")).string(), heatmap_svg(f, title));
    write_file_atomic((d / (std::string(stem) + ".glb")).string(), heatmap_glb(f, title));
    e.svg = (d.filename() / (std::string(stem) + ".svg")).generic_string();
    e.glb = (d.filename() / (std::string(stem) + ".glb")).generic_string();
    e.level = f.level;
    e.max = f.max;
    e.mean = f.mean;
    e.p95 = f.p95;
  } catch (const std::exception& ex) {
    e.error = ex.what();
  }
  return e;
}

}  // namespace

nlohmann::json SuspectResult::to_json(double threshold) const {
  nlohmann::json j;
  j["schema"] = kVerifyLineSchema;
  j["schema_version"] = kVerifyLineSchemaVersion;
  j["suspect"] = suspect;
  j["detected"] = !failed && id.detected;
  if (id.collusion.tested) j["collusion"] = id.collusion.to_json();
  if (failed) {
    j["asset"] = nullptr;
    j["message"] = nullptr;
    j["false_alarm_probability"] = 1.0;
    j["error"] = {{"kind", exit_code_name(error_code)}, {"message", error}};
    j["time_ms"] = time_ms;
    return j;
  }
  const bool extracted = !id.verdict.correspondence.empty();
  const Extraction& e = id.verdict.extraction;
  j["asset"] = id.detected ? or_null(id.asset) : nlohmann::json();
  j["record_id"] = id.detected && id.record_id ? nlohmann::json(id.record_id) : nlohmann::json();
  j["recipient"] = id.detected ? or_null(id.recipient) : nlohmann::json();
  j["message"] = id.detected ? nlohmann::json(bits_to_hex(e.decoded)) : nlohmann::json();
  j["decoded_message"] =
      extracted && !e.decoded.empty() ? nlohmann::json(bits_to_hex(e.decoded)) : nlohmann::json();
  j["expected_message"] =
      extracted ? nlohmann::json(bits_to_hex(id.verdict.expected)) : nlohmann::json();
  j["closest_asset"] = extracted ? or_null(id.asset) : nlohmann::json();
  j["false_alarm_probability"] = id.false_alarm_probability;
  j["single_false_alarm_probability"] = id.single_false_alarm_probability;
  j["threshold"] = threshold;
  j["records_tried"] = id.records_tried;
  j["records_searched"] = id.records_searched;
  j["groups_tried"] = id.groups_tried;
  j["synchronisations"] = id.synchronisations;
  j["bits_matched"] = e.bits_matched;
  j["bits_total"] = e.bits_total;
  j["correlation"] = e.correlation;
  j["correspondence"] = extracted ? nlohmann::json(id.verdict.correspondence) : nlohmann::json();
  j["fit_rms"] = extracted ? nlohmann::json(id.verdict.fit_rms) : nlohmann::json();
  j["cage"] =
      extracted ? nlohmann::json{{"index", id.verdict.cage_index}, {"label", id.verdict.cage_name}}
                : nlohmann::json();
  if (!id.sync.is_null()) {
    // The synchronisation's own figures: detected subdivision level and the fit residuals.
    j["level"] = id.sync.value("level", nlohmann::json());
    const nlohmann::json res = id.sync.value("residuals", nlohmann::json::array());
    j["sync_residual"] = res.empty() ? nlohmann::json() : res.back();
    j["sync"] = id.sync;
  } else {
    j["level"] = extracted ? nlohmann::json("cage") : nlohmann::json();
  }
  j["suspect_mesh"] = id.suspect_mesh;
  j["via"] = or_null(id.via);
  if (!id.reason.empty()) j["reason"] = id.reason;
  if (!evidence.svg.empty())
    j["evidence"] = {{"svg", evidence.svg},
                     {"glb", evidence.glb},
                     {"level", evidence.level},
                     {"max_distance", evidence.max},
                     {"mean_distance", evidence.mean}};
  else if (!evidence.error.empty())
    j["evidence"] = {{"error", evidence.error}};
  j["index_ms"] = id.index_ms;
  j["stage_ms"] = id.stage_ms;
  j["time_ms"] = time_ms;
  return j;
}

nlohmann::json BulkVerifySummary::to_json() const {
  return {{"suspects", suspects},
          {"detected", detected},
          {"not_detected", not_detected},
          {"errors", errors},
          {"records", records},
          {"elapsed_s", elapsed_s},
          {"suspects_per_second", elapsed_s > 0 ? static_cast<double>(suspects) / elapsed_s : 0.0}};
}

int bulk_exit_code(const BulkVerifySummary& s) {
  if (s.errors) return static_cast<int>(ExitCode::Input);
  return s.detected ? 0 : static_cast<int>(ExitCode::NotDetected);
}

BulkVerifySummary run_bulk_verify(const BulkVerifyOptions& o, const ResultSink& sink,
                                  const VerifyProgress& progress) {
  const auto t_start = Clock::now();
  if (o.identify.key.empty()) throw UsageError("no key: set CAGEMARK_KEY or pass --key-file");
  if (o.registry.empty() == o.records.empty())
    throw UsageError("verify needs either --registry REG or --record PATH (not both)");
  if (!(o.identify.threshold > 0 && o.identify.threshold < 1))
    throw UsageError("--max-false-alarm must be in (0, 1)");
  // Inputs, which no output (the HTML report, heat maps) may replace (core/file_io.h).
  for (const std::string& p : o.suspects) protect_file(p, kInputRole);
  for (const std::string& p : o.records) protect_file(p, kInputRole);
  protect_file(o.registry, kInputRole);
  std::unique_ptr<Registry> registry;
  std::unique_ptr<Identifier> identifier;
  if (!o.registry.empty()) {
    std::error_code ec;
    if (!fs::is_regular_file(o.registry, ec))
      throw UsageError("registry '" + o.registry + "' does not exist");
    registry = std::make_unique<Registry>(o.registry, false);
    // A registry edited behind cagemark's back could name another asset or recipient: refused.
    std::optional<IdentityKey> owner;
    if (!o.public_key.empty()) owner = IdentityKey::load_public(o.public_key);
    const RegistryCheck check = registry->check(owner ? &*owner : nullptr, o.tsa_certs);
    if (!check.ok())
      throw RecordError("registry '" + o.registry +
                        "' fails its integrity check, so it cannot name an asset or a "
                        "recipient: " +
                        check.summary() + " (all findings: `cagemark registry check " + o.registry +
                        "`)");
    identifier = std::make_unique<Identifier>(*registry, o.identify);
  } else {
    std::vector<std::pair<std::string, std::string>> texts;
    for (const std::string& r : o.records) texts.emplace_back(r, read_record_file(r));
    identifier = std::make_unique<Identifier>(texts, o.identify);
  }
  if (!o.evidence_dir.empty()) {
    std::error_code ec;
    fs::create_directories(o.evidence_dir, ec);
    if (!fs::is_directory(o.evidence_dir, ec))
      throw OutputError("cannot create report folder '" + o.evidence_dir + "'");
  }

  BulkVerifySummary summary;
  summary.records = identifier->reference_count();
  const std::size_t n = o.suspects.size();
  std::vector<std::optional<SuspectResult>> pending(n);
  std::size_t next = 0, done = 0;
  std::mutex mutex;

  auto run_one = [&](std::size_t i) {
    SuspectResult r;
    r.index = i;
    r.suspect = o.suspects[i];
    const auto t0 = Clock::now();
    try {
      const std::string sha = to_hex(sha256(read_file(r.suspect)));
      const std::unique_ptr<Asset> asset = read_asset(r.suspect);
      r.id = identifier->identify(*asset, sha);
      if (r.id.detected && !o.evidence_dir.empty() && r.id.reference)
        r.evidence = write_evidence(r, o.evidence_dir);
    } catch (const Error& e) {
      // The registry and records were opened and checked above, so what fails here is this
      // suspect (unreadable, unknown format, invalid mesh): a result, and the batch goes on.
      r.failed = true;
      r.error_code = e.code();
      r.error = e.what();
    } catch (const std::bad_alloc&) {
      r.failed = true;
      r.error_code = ExitCode::Internal;
      r.error = "out of memory";
    }
    r.id.reference.reset();
    r.id.fitted.resize(0, 3);
    r.time_ms = ms_since(t0);
    std::lock_guard<std::mutex> lock(mutex);
    ++done;
    ++summary.suspects;
    if (r.failed)
      ++summary.errors;
    else if (r.id.detected)
      ++summary.detected;
    else
      ++summary.not_detected;
    pending[i] = std::move(r);
    while (next < n && pending[next]) {
      if (sink) sink(*pending[next]);
      pending[next].reset();
      ++next;
    }
    if (progress) progress(done, n, summary);
  };
  tbb::task_arena arena(o.jobs > 0 ? o.jobs : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i) run_one(i);
                      });
  });
  summary.elapsed_s = ms_since(t_start) / 1000;
  return summary;
}

}  // namespace cagemark
