#include "pipeline/embed.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "formats/cage_io.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/version.h"
#include "metrics/distortion.h"
#include "record/record.h"
#include "watermark/codec.h"
#include "watermark/mark.h"

namespace cagemark {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Where the paper is silent on glTF-like inputs without a scheme: Loop for all-triangle
/// cages, otherwise Catmull-Clark (OpenSubdiv applies CC to mixed quad/triangle cages).
void resolve_scheme(Cage& cage, const std::optional<Scheme>& override_scheme) {
  if (override_scheme) {
    cage.tags.scheme = *override_scheme;
    cage.tags.scheme_given = true;
    return;
  }
  if (cage.tags.scheme_given) return;
  bool all_tris = true;
  for (auto s : cage.topology.face_sizes) all_tris = all_tris && s == 3;
  cage.tags.scheme = all_tris ? Scheme::Loop : Scheme::CatmullClark;
}

std::string sha256_hex(const std::string& bytes) { return to_hex(sha256(bytes)); }

}  // namespace

std::string default_record_path(const std::string& output) { return output + ".cagemark.json"; }

nlohmann::json EmbedReport::to_json() const {
  nlohmann::json j;
  j["record"] = record;
  j["output"] = output;
  j["cages"] = cages;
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

  EmbedReport report;
  report.output = o.output;
  report.record = record_path;

  auto t0 = Clock::now();
  CageDocument doc = read_cage(o.input);
  Cage cage = doc.cage;
  resolve_scheme(cage, o.scheme);
  validate_cage(cage);
  report.timings_ms["read"] = ms_since(t0);

  t0 = Clock::now();
  Prepared prepared = prepare_cage(cage, o.watermark, o.spectral);
  report.timings_ms["spectral"] = ms_since(t0);
  t0 = Clock::now();
  Positions marked = embed_positions(cage, prepared, o.message, o.key);
  report.timings_ms["embed"] = ms_since(t0);

  // Same format: keep every byte but the coordinates; else a fresh file of the output's format.
  const std::string out_bytes_prefix;
  const CageFormat out_format = format_from_path(o.output, out_bytes_prefix);
  t0 = Clock::now();
  std::string out_bytes;
  if (out_format == doc.format) {
    out_bytes = rewrite_positions(doc, marked);
  } else {
    Cage marked_cage = cage;
    marked_cage.positions = marked;
    out_bytes = serialize_cage(marked_cage, out_format);
  }
  report.timings_ms["serialize"] = ms_since(t0);

  // Self-check: what we are about to write must carry the whole mark.
  if (o.self_check) {
    t0 = Clock::now();
    CageDocument back = parse_cage(out_bytes, out_format, cage.name);
    if (back.cage.topology != cage.topology)
      throw InternalError("self-check: the written cage's topology differs from the input's");
    Extraction e = extract(prepared.plan, prepared.analysis, back.cage.positions, o.key, o.message);
    if (e.bits_matched != e.bits_total)
      throw CapacityError("self-check failed: the written file carries only " +
                          std::to_string(e.bits_matched) + "/" + std::to_string(e.bits_total) +
                          " bits (the output format's precision destroys the mark); raise "
                          "--strength or use a format with more precision");
    report.timings_ms["self_check"] = ms_since(t0);
  }

  CageRecord cr;
  cr.index = 0;
  cr.original = cage;
  cr.normalisation = prepared.analysis.normalisation;
  cr.plan = prepared.plan;
  cr.message = o.message;
  cr.basis_solver = prepared.analysis.basis.solver;
  cr.basis_digest = basis_digest(prepared.analysis.basis, prepared.plan.used());

  nlohmann::json cj;
  cj["index"] = 0;
  cj["name"] = cage.name;
  cj["vertices"] = cage.num_vertices();
  cj["faces"] = cage.topology.num_faces();
  cj["scheme"] = scheme_name(cage.tags.scheme);
  cj["rate"] = "1/" + std::to_string(prepared.plan.rate_inverse());
  cj["code_length"] = prepared.plan.code_length;
  cj["coefficients_used"] = prepared.plan.used();
  cj["copies"] = prepared.plan.copies();
  cj["T"] = prepared.plan.T;
  cj["solver"] = prepared.analysis.basis.solver;
  {
    const double side = bounding_box(cage.positions).largest_side();
    const Positions d = marked - cage.positions;
    cj["cage_displacement"] = {{"rms", std::sqrt(d.rowwise().squaredNorm().mean()) / side},
                               {"max", d.rowwise().norm().maxCoeff() / side}};
  }
  if (o.distortion) {
    t0 = Clock::now();
    Distortion dist = surface_distortion(cage, marked, o.distortion_level);
    cj["distortion"] = {{"l1", dist.l1}, {"l2", dist.l2}, {"linf", dist.linf},
                        {"level", dist.level}, {"samples", dist.samples},
                        {"units", "fraction of the bounding box's largest side"}};
    report.timings_ms["distortion"] = ms_since(t0);
  }
  cr.embed_report = cj;
  report.cages.push_back(cj);

  Record rec;
  rec.tool_version = tool_version();
  rec.key_id = key_id(o.key);
  rec.asset_format = format_name(doc.format);
  rec.input_path = o.input;
  rec.input_sha256 = sha256_hex(doc.source);
  rec.output_path = o.output;
  rec.output_sha256 = sha256_hex(out_bytes);
  rec.cages.push_back(std::move(cr));

  t0 = Clock::now();
  const std::string record_text = serialize_record(rec, o.key);
  write_file_atomic(o.output, out_bytes);
  try {
    write_file_atomic(record_path, record_text);
  } catch (...) {
    std::remove(o.output.c_str());  // never leave a marked asset without its record
    throw;
  }
  report.timings_ms["write"] = ms_since(t0);
  report.timings_ms["total"] = ms_since(t_start);
  return report;
}

}  // namespace cagemark
