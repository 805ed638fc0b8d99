#include "pipeline/embed.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "core/file_io.h"
#include "core/version.h"
#include "evidence/timestamp.h"
#include "metrics/distortion.h"
#include "pipeline/verify.h"
#include "record/record.h"
#include "watermark/mark.h"

namespace cagemark {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// --scheme, else what the file says, else resolve_default_scheme (mesh/cage.h).
void resolve_scheme(Cage& cage, const std::optional<Scheme>& override_scheme) {
  if (override_scheme) {
    cage.tags.scheme = *override_scheme;
    cage.tags.scheme_given = true;
    return;
  }
  resolve_default_scheme(cage);
}

/// A private folder next to the output: files are written and checked there, then renamed into
/// place, so a failed self-check or a crash never leaves a partial or unverified output.
class Staging {
 public:
  explicit Staging(const std::string& output) {
    fs::path dir = fs::path(output).has_parent_path() ? fs::path(output).parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
      throw OutputError("cannot write '" + output + "': folder '" + dir.string() + "' does not exist");
    std::string tmpl = (dir / ".cagemark-stage-XXXXXX").string();
    if (!::mkdtemp(tmpl.data()))
      throw OutputError("cannot create a staging folder in '" + dir.string() + "'");
    path_ = tmpl;
    out_dir_ = dir;
  }
  ~Staging() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  /// Staged location of a final path (same file name; siblings keep their relative names).
  fs::path staged(const std::string& final_path) const {
    return path_ / fs::path(final_path).lexically_relative(out_dir_);
  }
  void write(const std::vector<WrittenFile>& files) {
    for (const WrittenFile& f : files) {
      fs::path p = staged(f.path);
      std::error_code ec;
      fs::create_directories(p.parent_path(), ec);
      write_file_atomic(p.string(), f.bytes);
    }
  }
  /// Renames every staged file onto its final path (atomic per file).
  void commit(const std::vector<WrittenFile>& files) {
    for (const WrittenFile& f : files) {
      std::error_code ec;
      fs::create_directories(fs::path(f.path).has_parent_path() ? fs::path(f.path).parent_path() : ".", ec);
      fs::rename(staged(f.path), f.path, ec);
      if (ec) throw OutputError("cannot write '" + f.path + "': " + ec.message());
    }
  }

 private:
  fs::path path_, out_dir_;
};

}  // namespace

std::string default_record_path(const std::string& output) { return output + ".cagemark.json"; }

std::string sign_and_timestamp(const Record& record, const Bytes& key, const EvidenceOptions& o) {
  const std::string text = serialize_record(record, key, o.signer.get());
  if (o.tsa_url.empty()) return text;
  const Record signed_record = parse_record_unauthenticated(text);
  const TimestampToken token = fetch_timestamp(o.tsa_url, timestamp_imprint(signed_record));
  return attach_timestamp(text, token.der);
}

nlohmann::json EmbedReport::to_json() const {
  nlohmann::json j;
  j["record"] = record;
  j["output"] = output;
  j["files"] = files;
  j["cages"] = cages;
  j["skipped"] = skipped;
  if (!cages.empty() && cages[0].contains("distortion")) j["distortion"] = cages[0]["distortion"];
  j["timings_ms"] = timings_ms;
  return j;
}

EmbedReport embed_file(const EmbedOptions& o) {
  const auto t_start = Clock::now();
  if (o.input.empty() || o.output.empty()) throw UsageError("embed needs an input and an output path");
  const std::string record_path = o.record.empty() ? default_record_path(o.output) : o.record;
  if (same_file(o.input, o.output))
    throw UsageError("output '" + o.output + "' is the input file; cagemark never overwrites its input");
  if (same_file(o.input, record_path) || same_file(o.output, record_path))
    throw UsageError("record path '" + record_path + "' collides with the input or output");
  if (o.key.empty()) throw UsageError("no key: set CAGEMARK_KEY or pass --key-file");
  (void)asset_format_from_path(o.output, "");  // refuse an unknown output extension before any work

  EmbedReport report;
  report.output = o.output;
  report.record = record_path;

  auto t0 = Clock::now();
  std::unique_ptr<Asset> asset = read_asset(o.input);
  report.timings_ms["read"] = ms_since(t0);

  Record rec;
  rec.tool_version = tool_version();
  rec.key_id = key_id(o.key);
  rec.asset_format = asset_format_name(asset->format);
  rec.input_path = o.input;
  rec.input_sha256 = to_hex(sha256(read_file(o.input)));
  rec.output_path = o.output;

  std::vector<Positions> marked(asset->meshes.size());
  std::vector<Prepared> prepared(asset->meshes.size());
  for (std::size_t i = 0; i < asset->meshes.size(); ++i) {
    Cage cage = asset->meshes[i].cage;
    resolve_scheme(cage, o.scheme);
    validate_cage(cage);
    t0 = Clock::now();
    try {
      prepared[i] = prepare_cage(cage, o.watermark, o.spectral);
    } catch (const CapacityError& e) {
      // An asset with several meshes gets a mark in each cage large enough.
      if (asset->meshes.size() == 1) throw;
      report.skipped.push_back({{"index", i}, {"label", asset->meshes[i].label}, {"reason", e.what()}});
      continue;
    }
    report.timings_ms["spectral"] += ms_since(t0);
    t0 = Clock::now();
    marked[i] = embed_positions(cage, prepared[i], o.message, o.key);
    report.timings_ms["embed"] += ms_since(t0);

    CageRecord cr;
    cr.index = i;
    cr.label = asset->meshes[i].label;
    cr.where = asset->meshes[i].where;
    cr.original = cage;
    cr.normalisation = prepared[i].analysis.normalisation;
    cr.plan = prepared[i].plan;
    cr.message = o.message;
    cr.basis_solver = prepared[i].analysis.basis.solver;
    cr.basis_digest = basis_digest(prepared[i].analysis.basis, prepared[i].plan.used());

    nlohmann::json cj;
    cj["index"] = i;
    cj["label"] = asset->meshes[i].label;
    cj["vertices"] = cage.num_vertices();
    cj["faces"] = cage.topology.num_faces();
    cj["scheme"] = scheme_name(cage.tags.scheme);
    cj["rate"] = "1/" + std::to_string(cr.plan.rate_inverse());
    cj["code_length"] = cr.plan.code_length;
    cj["coefficients_used"] = cr.plan.used();
    cj["copies"] = cr.plan.copies();
    cj["T"] = cr.plan.T;
    cj["solver"] = cr.basis_solver;
    const double side = bounding_box(cage.positions).largest_side();
    const Positions d = marked[i] - cage.positions;
    cj["cage_displacement"] = {{"rms", std::sqrt(d.rowwise().squaredNorm().mean()) / side},
                               {"max", d.rowwise().norm().maxCoeff() / side}};
    if (o.distortion) {
      t0 = Clock::now();
      const std::size_t nv = cage.num_vertices();
      // Level 3 as the paper's Table 2 for cage-sized meshes; above 3k vertices level 1 already
      // samples every face 4 times, and level 3 would cost more than the embed itself.
      const int level = o.distortion_level >= 0 ? o.distortion_level : nv <= 3000 ? 3 : 1;
      Distortion dist = surface_distortion(cage, marked[i], level);
      cj["distortion"] = {{"l1", dist.l1}, {"l2", dist.l2}, {"linf", dist.linf},
                          {"level", dist.level}, {"samples", dist.samples},
                          {"units", "fraction of the bounding box's largest side"}};
      report.timings_ms["distortion"] += ms_since(t0);
    }
    cr.embed_report = cj;
    report.cages.push_back(cj);
    report.marked.push_back(marked[i]);
    rec.cages.push_back(std::move(cr));
  }
  if (rec.cages.empty()) throw CapacityError("no cage of '" + o.input + "' is large enough for the payload");

  t0 = Clock::now();
  std::vector<WrittenFile> files = write_asset_as(*asset, o.output, marked, o.write);
  report.timings_ms["serialize"] = ms_since(t0);
  for (const auto& f : files) {
    if (same_file(f.path, o.input)) throw UsageError("output file '" + f.path + "' would overwrite the input");
    report.files.push_back(f.path);
  }
  rec.output_sha256 = to_hex(sha256(files.at(0).bytes));

  Staging stage(o.output);
  stage.write(files);
  if (o.self_check) {
    // Read our own output back exactly as a verifier would (decoding any compression) and
    // demand the whole mark from every marked cage.
    t0 = Clock::now();
    std::unique_ptr<Asset> back = read_asset(stage.staged(o.output).string());
    std::vector<const Cage*> meshes;
    for (const AssetMesh& m : back->meshes) meshes.push_back(&m.cage);
    for (const CageRecord& cr : rec.cages) {
      const std::size_t i = cr.index;
      const CageVerdict best = verify_cage_among(
          cr, prepared[i].analysis, meshes, o.key, Align::Similarity, kDefaultThreshold,
          [](const CageVerdict& v, const CageVerdict& b) {
            return v.extraction.bits_matched > b.extraction.bits_matched;
          },
          [&cr](const CageVerdict& v) { return v.extraction.bits_matched == cr.plan.bits; });
      if (best.extraction.bits_matched != cr.plan.bits)
        throw CapacityError("self-check failed for " + cr.label + ": the written file carries only " +
                            std::to_string(best.extraction.bits_matched) + "/" +
                            std::to_string(cr.plan.bits) +
                            " bits (the output's precision or compression destroys the mark); raise "
                            "--strength, or for Draco raise --draco-bits or use --no-draco; nothing "
                            "was written");
    }
    report.timings_ms["self_check"] = ms_since(t0);
  }

  t0 = Clock::now();
  const std::string record_text = sign_and_timestamp(rec, o.key, o.evidence);
  stage.commit(files);
  try {
    write_file_atomic(record_path, record_text);
  } catch (...) {
    for (const auto& f : files) std::remove(f.path.c_str());  // never a marked asset without its record
    throw;
  }
  report.timings_ms["write"] = ms_since(t0);
  report.timings_ms["total"] = ms_since(t_start);
  return report;
}

}  // namespace cagemark
