#include "pipeline/embed.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "core/clock.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/version.h"
#include "evidence/timestamp.h"
#include "metrics/distortion.h"
#include "pipeline/inspect.h"
#include "pipeline/verify.h"
#include "record/record.h"
#include "watermark/mark.h"

namespace cagemark {

namespace fs = std::filesystem;

namespace {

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
    fs::path dir =
        fs::path(output).has_parent_path() ? fs::path(output).parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
      throw OutputError("cannot write '" + output + "': folder '" + dir.string() +
                        "' does not exist");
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
    for (const WrittenFile& f : files) check_output_path(f.path);
    for (const WrittenFile& f : files) {
      std::error_code ec;
      fs::create_directories(
          fs::path(f.path).has_parent_path() ? fs::path(f.path).parent_path() : ".", ec);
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
  std::string text = serialize_record(record, key, o.signer.get());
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

namespace {

/// One cage being marked: its plan, marked positions, record entry and report line.
struct MarkedCage {
  std::size_t index = 0;
  Prepared prepared;
  Positions marked;
  CageRecord record;
  nlohmann::json report;
  bool skipped = false;
  Positions seen;  ///< what the self-check read back when it passed (to notice later changes)
};

void skip(EmbedReport& report, const AssetMesh& m, std::size_t index, const std::string& reason,
          const std::string& detail) {
  report.skipped.push_back({{"index", index},
                            {"label", m.label},
                            {"vertices", m.cage.num_vertices()},
                            {"reason", reason},
                            {"detail", detail}});
}

/// The watermark options of an embed: a signed record's mark binds its message (evidence that
/// cannot be fitted to a suspect after the fact, docs/threat-model.md); an unsigned one is the
/// mark of every earlier version, bit for bit.
WatermarkOptions bound_if_signed(const EmbedOptions& o) {
  WatermarkOptions w = o.watermark;
  if (o.evidence.signer) w.bind_message = true;
  return w;
}

/// What the manifold split of a non-manifold cage did (mesh/manifold_split.h).
nlohmann::json split_json(const ManifoldSplit& s) {
  nlohmann::json j = manifold_split_json(s);
  j["marked_vertices"] = s.topology.num_vertices;
  j["note"] =
      "marked on its manifold split: every non-manifold edge cut, every vertex copied once per "
      "fan; the file keeps its topology, each vertex at the mean of its copies' marked positions";
  return j;
}

/// The report line of a marked cage (counts, plan, displacement, distortion).
nlohmann::json cage_report(const EmbedOptions& o, const Cage& cage, const MarkedCage& mc,
                           const std::string& label, EmbedReport& report) {
  const Plan& plan = mc.prepared.plan;
  nlohmann::json cj;
  cj["index"] = mc.index;
  cj["label"] = label;
  cj["vertices"] = cage.num_vertices();
  cj["faces"] = cage.topology.num_faces();
  cj["scheme"] = scheme_name(cage.tags.scheme);
  cj["rate"] = "1/" + std::to_string(plan.rate_inverse());
  cj["code_length"] = plan.code_length;
  cj["coefficients_used"] = plan.used();
  cj["copies"] = plan.copies();
  cj["T"] = plan.T;
  cj["solver"] = mc.prepared.analysis.basis.solver;
  cj["layout"] = layout_name(plan.layout);
  if (!mc.prepared.analysis.group.elements.empty()) {
    nlohmann::json sj = group_json(mc.prepared.analysis.group);
    if (plan.layout == Layout::Invariant) {
      sj["carriers"] = plan.carriers;
      sj["carrier_amplitude"] = plan.carrier_amplitude;
    }
    sj["note"] = plan.layout_note;
    cj["symmetry"] = sj;
  }
  if (const auto& split = mc.prepared.analysis.split) cj["non_manifold"] = split_json(*split);
  const double side = bounding_box(cage.positions).largest_side();
  const Positions d = mc.marked - cage.positions;
  cj["cage_displacement"] = {{"rms", std::sqrt(d.rowwise().squaredNorm().mean()) / side},
                             {"max", d.rowwise().norm().maxCoeff() / side}};
  if (o.distortion) {
    const auto t0 = Clock::now();
    const std::size_t nv = cage.num_vertices();
    // Level 3 as the paper's Table 2 for cage-sized meshes; above 3k vertices level 1 already
    // samples every face 4 times, and level 3 would cost more than the embed itself.
    const int level = o.distortion_level >= 0 ? o.distortion_level : nv <= 3000 ? 3 : 1;
    // A non-manifold cage's surface is its split's (the surface the mark was planned on).
    const auto& split = mc.prepared.analysis.split;
    const Distortion dist =
        split ? surface_distortion(split_cage(cage, *split), split_rows(mc.marked, *split), level)
              : surface_distortion(cage, mc.marked, level);
    cj["distortion"] = {
        {"l1", dist.l1},           {"l2", dist.l2},
        {"linf", dist.linf},       {"level", dist.level},
        {"samples", dist.samples}, {"units", "fraction of the bounding box's largest side"}};
    report.timings_ms["distortion"] += ms_since(t0);
  }
  return cj;
}

/// Step 1: plans and marks every cage large enough; the others are skipped (a single-cage
/// asset, or --require-all, refuses instead).
std::vector<MarkedCage> mark_cages(const EmbedOptions& o, const Asset& asset, EmbedReport& report) {
  std::vector<MarkedCage> out;
  for (std::size_t i = 0; i < asset.meshes.size(); ++i) {
    Cage cage = asset.meshes[i].cage;
    resolve_scheme(cage, o.scheme);
    try {
      // A non-manifold mesh is marked on its manifold split (mesh/manifold_split.h); only
      // polygons that no split can fix (degenerate faces, non-finite points) are refused here.
      validate_polygon_cage(cage);
    } catch (const InputError& e) {  // e.g. one degenerate mesh among many: not a cage
      if (asset.meshes.size() == 1 || o.require_all) throw;
      skip(report, asset.meshes[i], i, "invalid-cage", e.what());
      continue;
    }
    MarkedCage mc;
    mc.index = i;
    auto t0 = Clock::now();
    try {
      mc.prepared = prepare_cage(cage, bound_if_signed(o), o.spectral);
    } catch (const CapacityError& e) {
      if (asset.meshes.size() == 1 || o.require_all) throw;
      skip(report, asset.meshes[i], i, "capacity", e.what());
      continue;
    }
    report.timings_ms["spectral"] += ms_since(t0);
    t0 = Clock::now();
    mc.marked = embed_positions(cage, mc.prepared, o.message, o.key);
    report.timings_ms["embed"] += ms_since(t0);
    CageRecord& cr = mc.record;
    cr.index = i;
    cr.label = asset.meshes[i].label;
    cr.where = asset.meshes[i].where;
    cr.original = cage;
    cr.normalisation = mc.prepared.analysis.normalisation;
    cr.plan = mc.prepared.plan;
    cr.message = o.message;
    cr.basis_solver = mc.prepared.analysis.basis.solver;
    cr.basis_digest = basis_digest(mc.prepared.analysis.basis, mc.prepared.plan.used());
    mc.report = cage_report(o, cage, mc, asset.meshes[i].label, report);
    out.push_back(std::move(mc));
  }
  return out;
}

/// The files of the asset with every cage not skipped marked, and the writer's notes.
std::vector<WrittenFile> write_marked(const Asset& asset, const EmbedOptions& o,
                                      const std::vector<MarkedCage>& cages,
                                      const std::map<std::size_t, int>& bits,
                                      nlohmann::json& notes) {
  std::vector<Positions> positions(asset.meshes.size());
  for (const MarkedCage& c : cages)
    if (!c.skipped) positions[c.index] = c.marked;
  AssetWriteOptions w = o.write;
  for (const auto& [mesh, b] : bits) w.mesh_draco_bits[mesh] = b;
  notes = nlohmann::json::object();
  w.notes = &notes;
  return write_asset_as(asset, o.output, positions, w);
}

/// Bits of cage `c` found in the read-back output: in the mesh of the same index when the
/// output has the input's meshes (always, but for a format change that merges), without
/// synchronisation — our own output must be found by identity, registration or nearest vertices
/// (Draco's merged points); where it is not, its precision destroyed the cage, and fitting it
/// would only cost seconds per attempt. Otherwise the output's meshes are searched as verify does.
std::size_t bits_back(const MarkedCage& c, const Asset& back, std::size_t asset_meshes,
                      const EmbedOptions& o) {
  if (back.meshes.size() == asset_meshes) {
    const Cage& m = back.meshes[c.index].cage;
    return verify_cage(c.record, c.prepared.analysis, m.topology, m.positions, o.key,
                       Align::Similarity, kDefaultThreshold, false)
        .extraction.bits_matched;
  }
  std::vector<const Cage*> meshes;
  for (const AssetMesh& m : back.meshes) meshes.push_back(&m.cage);
  const std::size_t total = c.record.plan.bits;
  const CageVerdict best = verify_cage_among(
      c.record, c.prepared.analysis, meshes, o.key, Align::Similarity, kDefaultThreshold,
      [](const CageVerdict& v, const CageVerdict& b) {
        return v.extraction.bits_matched > b.extraction.bits_matched;
      },
      [total](const CageVerdict& v) { return v.extraction.bits_matched == total; });
  return best.extraction.bits_matched;
}

/// The Draco POSITION bits the writer used for mesh `i` (0: not re-encoded with Draco).
int draco_bits_written(const nlohmann::json& notes, std::size_t i) {
  const std::string k = std::to_string(i);
  if (!notes.contains(k) || !notes[k].contains("draco")) return 0;
  return notes[k]["draco"].value("position_bits", 0);
}

/// Step 2, the per-mesh policy: writes, reads back and verifies every marked cage; a cage whose
/// mark does not come back whole gets one more Draco POSITION bit at a time (up to
/// max_draco_bits: the smallest value that passes), else it is left unmarked and reported.
/// Returns the files of the last write, staged.
std::vector<WrittenFile> self_check(const EmbedOptions& o, const Asset& asset,
                                    std::vector<MarkedCage>& cages, Staging& stage,
                                    EmbedReport& report, nlohmann::json& notes) {
  std::map<std::size_t, int> bits;
  std::map<std::size_t, std::vector<nlohmann::json>>
      tried;  // per cage: {bits, matched} per attempt
  std::vector<std::size_t> pending;
  for (std::size_t k = 0; k < cages.size(); ++k) pending.push_back(k);
  std::vector<WrittenFile> files;
  std::unique_ptr<Asset> back;
  while (true) {
    files = write_marked(asset, o, cages, bits, notes);
    stage.write(files);
    back = read_asset(stage.staged(o.output).string());
    std::vector<std::size_t> failing;
    for (std::size_t k : pending) {
      MarkedCage& c = cages[k];
      const std::size_t got = bits_back(c, *back, asset.meshes.size(), o);
      const int b = draco_bits_written(notes, c.index);
      tried[k].push_back({{"draco_bits", b}, {"bits_matched", got}});
      if (got == c.record.plan.bits) {
        if (back->meshes.size() == asset.meshes.size())
          c.seen = back->meshes[c.index].cage.positions;
        continue;
      }
      if (b > 0 && b < o.max_draco_bits) {
        bits[c.index] = b + 1;
        failing.push_back(k);
        continue;
      }
      c.skipped = true;
      bits.erase(c.index);
      std::string detail = "self-check: the written file carries only " + std::to_string(got) +
                           "/" + std::to_string(c.record.plan.bits) +
                           " bits of its mark (the output's precision or " +
                           "compression destroys it)";
      if (b > 0)
        detail += "; Draco POSITION bits " +
                  std::to_string(tried[k].front()["draco_bits"].get<int>()) + ".." +
                  std::to_string(b) + " tried (--max-draco-bits " +
                  std::to_string(o.max_draco_bits) + ")";
      skip(report, asset.meshes[c.index], c.index, "self-check", detail);
      report.skipped.back()["attempts"] = tried[k];
      failing.push_back(k);  // written once more, unmarked
    }
    if (failing.empty()) break;
    pending.clear();
    for (std::size_t k : failing)
      if (!cages[k].skipped) pending.push_back(k);
  }
  // A cage that passed before another one changed must read back as it did (each mesh is written
  // on its own, so it does); if not, it is checked again.
  for (MarkedCage& c : cages) {
    if (c.skipped) continue;
    const bool same = back->meshes.size() == asset.meshes.size() && c.seen.size() > 0 &&
                      back->meshes[c.index].cage.positions.rows() == c.seen.rows() &&
                      back->meshes[c.index].cage.positions == c.seen;
    if (!same && bits_back(c, *back, asset.meshes.size(), o) != c.record.plan.bits)
      throw InternalError("self-check: " + c.record.label +
                          " lost its mark when another mesh was written again");
  }
  for (auto& [k, attempts] : tried)
    if (!cages[k].skipped && attempts.size() > 1) cages[k].report["draco_bits_attempts"] = attempts;
  return files;
}

/// Refuses when nothing (or, with --require-all, not everything) could be marked.
void check_outcome(const EmbedOptions& o, const Asset& asset, const std::vector<MarkedCage>& cages,
                   const EmbedReport& report) {
  const bool any =
      std::any_of(cages.begin(), cages.end(), [](const MarkedCage& c) { return !c.skipped; });
  if (any && (report.skipped.empty() || !o.require_all)) return;
  std::string why;
  for (const auto& s : report.skipped)
    why += (why.empty() ? "" : "; ") + s["label"].get<std::string>() + " (" +
           std::to_string(s["vertices"].get<std::size_t>()) +
           " vertices): " + s["detail"].get<std::string>();
  if (asset.meshes.size() == 1 && !report.skipped.empty())
    throw CapacityError("self-check failed for " + report.skipped[0]["label"].get<std::string>() +
                        ": " + report.skipped[0]["detail"].get<std::string>() +
                        "; raise --strength, or for Draco raise --max-draco-bits or use "
                        "--no-draco; nothing was written");
  if (!any)
    throw CapacityError("no mesh of '" + o.input + "' can carry the mark: " + why +
                        "; nothing was written");
  throw CapacityError("--require-all: " + std::to_string(report.skipped.size()) + " of " +
                      std::to_string(asset.meshes.size()) +
                      " meshes cannot carry the mark: " + why + "; nothing was written");
}

}  // namespace

EmbedReport embed_file(const EmbedOptions& o) {
  const auto t_start = Clock::now();
  if (o.input.empty() || o.output.empty())
    throw UsageError("embed needs an input and an output path");
  const std::string record_path = o.record.empty() ? default_record_path(o.output) : o.record;
  if (same_file(o.input, o.output))
    throw UsageError("output '" + o.output +
                     "' is the input file; cagemark never overwrites its input");
  if (same_file(o.input, record_path) || same_file(o.output, record_path))
    throw UsageError("record path '" + record_path + "' collides with the input or output");
  if (o.key.empty()) throw UsageError("no key: set CAGEMARK_KEY or pass --key-file");
  // Neither the output nor the record may be the key file or an input (core/file_io.h): refused
  // here before any work, and again for every file as it is written.
  protect_file(o.input, kInputRole);
  check_output_path(o.output);
  check_output_path(record_path);
  (void)asset_format_from_path(o.output, "");  // refuse an unknown output extension before any work

  EmbedReport report;
  report.output = o.output;
  report.record = record_path;

  auto t0 = Clock::now();
  std::unique_ptr<Asset> asset = read_asset(o.input);
  report.timings_ms["read"] = ms_since(t0);

  std::vector<MarkedCage> cages = mark_cages(o, *asset, report);
  if (cages.empty())
    throw CapacityError("no cage of '" + o.input + "' is large enough for the payload");
  if (o.require_all) check_outcome(o, *asset, cages, report);

  Staging stage(o.output);
  std::vector<WrittenFile> files;
  nlohmann::json notes;
  t0 = Clock::now();
  if (o.self_check) {
    // Read our own output back exactly as a verifier would (decoding any compression) and
    // demand the whole mark from every marked cage.
    files = self_check(o, *asset, cages, stage, report, notes);
    report.timings_ms["self_check"] = ms_since(t0);
    check_outcome(o, *asset, cages, report);
  } else {
    files = write_marked(*asset, o, cages, {}, notes);
    stage.write(files);
    report.timings_ms["serialize"] = ms_since(t0);
  }
  for (const auto& f : files) {
    if (same_file(f.path, o.input))
      throw UsageError("output file '" + f.path + "' would overwrite the input");
    check_output_path(f.path);
    report.files.push_back(f.path);
  }

  Record rec;
  rec.tool_version = tool_version();
  rec.key_id = key_id(o.key);
  rec.asset_format = asset_format_name(asset->format);
  rec.input_path = o.input;
  rec.input_sha256 = to_hex(sha256(read_file(o.input)));
  rec.output_path = o.output;
  rec.output_sha256 = to_hex(sha256(files.at(0).bytes));
  for (MarkedCage& c : cages) {
    if (c.skipped) continue;
    const std::string k = std::to_string(c.index);
    if (notes.contains(k) && notes[k].contains("draco")) {
      c.report["draco"] = notes[k]["draco"];
      c.report["draco"]["note"] =
          "re-encoded with Draco: its points are merged and split anew (points_in -> "
          "points_out) and every quantised attribute is quantised again at the input's bits";
    }
    c.record.embed_report = c.report;
    report.cages.push_back(c.report);
    report.marked.push_back(c.marked);
    rec.cages.push_back(std::move(c.record));
  }
  rec.skipped = report.skipped;

  t0 = Clock::now();
  const std::string record_text = sign_and_timestamp(rec, o.key, o.evidence);
  stage.commit(files);
  try {
    write_file_atomic(record_path, record_text, FileAccess::Private);  // it holds the original cage
  } catch (...) {
    for (const auto& f : files)
      std::remove(f.path.c_str());  // never a marked asset without its record
    throw;
  }
  report.timings_ms["write"] = ms_since(t0);
  report.timings_ms["total"] = ms_since(t_start);
  return report;
}

}  // namespace cagemark
