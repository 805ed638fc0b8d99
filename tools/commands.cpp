#include "commands.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "core/file_io.h"
#include "formats/asset.h"
#include "metrics/distortion.h"
#include "pipeline/attack.h"
#include "pipeline/compare.h"
#include "pipeline/convert.h"
#include "pipeline/inspect.h"
#include "pipeline/refine.h"
#include "robustness/draco_sweep.h"

namespace cagemark {

namespace {

std::string fmt(double v, int prec = 4) {
  std::ostringstream s;
  s << std::setprecision(prec) << v;
  return s.str();
}

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

}  // namespace

int cmd_embed(const EmbedOptions& o, bool json, std::ostream& out, std::ostream&) {
  EmbedReport r = embed_file(o);
  if (json) {
    out << r.to_json().dump(2) << "\n";
    return 0;
  }
  out << "marked " << o.input << " -> " << r.output << "\n";
  for (const auto& c : r.cages) {
    if (r.cages.size() + r.skipped.size() > 1) out << "  " << c["label"].get<std::string>() << "\n";
    out << "  cage: " << c["vertices"].get<std::size_t>() << " vertices, "
        << c["faces"].get<std::size_t>() << " faces, scheme " << c["scheme"].get<std::string>()
        << "\n"
        << "  code: " << o.watermark.bits << " bits, rate " << c["rate"].get<std::string>() << ", "
        << c["code_length"].get<std::size_t>() << " coded bits on "
        << c["coefficients_used"].get<std::size_t>() << " coefficients per axis ("
        << c["copies"].get<std::size_t>() << " copies), T = " << c["T"].get<std::size_t>() << ", "
        << c["solver"].get<std::string>() << " basis\n";
    if (c.contains("non_manifold")) {
      const auto& n = c["non_manifold"];
      out << "  non-manifold: marked on its manifold split ("
          << n["non_manifold_edges"].get<std::size_t>() << " edges cut, "
          << n["split_vertices"].get<std::size_t>() << " vertices split ("
          << n["bow_tie_vertices"].get<std::size_t>() << " bow-ties), "
          << n["added_vertices"].get<std::size_t>()
          << " vertex copies added); each vertex written at its copies' mean\n";
    }
    if (c.contains("distortion"))
      out << "  distortion (limit surface, level " << c["distortion"]["level"].get<int>()
          << ", fraction of bbox): L1 " << sci(c["distortion"]["l1"].get<double>()) << ", L2 "
          << sci(c["distortion"]["l2"].get<double>()) << ", Linf "
          << sci(c["distortion"]["linf"].get<double>()) << "\n";
    if (c.contains("draco")) {
      const auto& d = c["draco"];
      out << "  Draco: re-encoded at " << d["position_bits"].get<int>() << " POSITION bits"
          << (c.contains("draco_bits_attempts") ? " (raised for the mark to survive)" : "") << ", "
          << d["points_in"].get<std::size_t>() << " -> " << d["points_out"].get<std::size_t>()
          << " points (Draco merges and splits points)";
      if (d.contains("requantised") && !d["requantised"].empty()) {
        out << "; re-quantised at the input's bits:";
        for (auto it = d["requantised"].begin(); it != d["requantised"].end(); ++it)
          out << " " << it.key() << " " << it.value().get<int>();
      }
      out << "\n";
    }
  }
  for (const auto& s : r.skipped)
    out << "  skipped " << s["label"].get<std::string>() << " (" << s["vertices"].get<std::size_t>()
        << " vertices, left unmarked): " << s["detail"].get<std::string>() << "\n";
  out << "  record: " << r.record << "\n"
      << "  time: " << fmt(r.timings_ms.at("total"), 3) << " ms\n";
  return 0;
}

int cmd_verify(const VerifyOptions& o, bool json, std::ostream& out, std::ostream&) {
  protect_file(o.suspect, kInputRole);
  protect_file(o.record, kInputRole);
  VerifyReport r = verify_file(o);
  if (json) {
    out << r.to_json().dump(2) << "\n";
  } else {
    out << (r.detected ? "DETECTED" : "NOT DETECTED") << "  " << o.suspect << "\n";
    if (!r.reason.empty()) out << "  " << r.reason << "\n";
    for (const std::string& n : r.notes) out << "  note: " << n << "\n";
    if (r.signed_time.is_object())
      out << "  record signed time: "
          << (r.signed_time["time"].is_string() ? r.signed_time["time"].get<std::string>()
                                                : std::string("none"))
          << " (" << r.signed_time["note"].get<std::string>() << ")\n";
    for (const CageVerdict& c : r.cages) {
      out << "  cage " << c.cage_index << " (" << c.cage_name << "): ";
      if (c.correspondence == "none") {
        out << "no correspondence: " << c.reason << "\n";
        continue;
      }
      const Extraction& e = c.extraction;
      out << e.bits_matched << "/" << e.bits_total << " bits, correlation " << fmt(e.correlation, 4)
          << "%, false-alarm probability " << sci(e.false_alarm_probability) << " (threshold "
          << sci(r.threshold) << ")\n"
          << "    decoded message " << bits_to_hex(e.decoded) << ", expected "
          << bits_to_hex(c.expected) << ", correspondence " << c.correspondence
          << ", mark strength " << fmt(e.mark_strength, 3) << "\n";
      if (c.synchronisation.is_object()) {
        const auto& sj = c.synchronisation;
        const auto& res = sj["residuals"];
        out << "    synchronisation: level " << sj["level"].get<std::string>() << " ("
            << sj["mode"].get<std::string>() << "), " << sj["iterations"].get<int>()
            << " iterations, residual "
            << (res.empty() ? std::string("-") : sci(res.back().get<double>())) << " of the bbox, "
            << fmt(sj["timings_ms"]["total"].get<double>(), 3) << " ms\n";
      }
    }
    if (!r.cages.empty()) out << "  note: " << kFalseAlarmAssumption << "\n";
  }
  return r.detected ? 0 : static_cast<int>(ExitCode::NotDetected);
}

int cmd_attack(const AttackOptions& o, bool json, std::ostream& out, std::ostream&) {
  protect_file(o.input, kInputRole);  // no output may replace it (core/file_io.h)
  const AttackReport r = attack_file(o);
  if (json)
    out << r.to_json().dump(2) << "\n";
  else
    out << "attacked " << o.input << " -> " << r.output << " (" << r.applied.dump() << ", seed "
        << r.seed << ")\n";
  return 0;
}

int cmd_subdivide(const SubdivideOptions& o, bool json, std::ostream& out, std::ostream&) {
  protect_file(o.input, kInputRole);
  const SubdivideReport r = subdivide_file(o);
  if (json) {
    out << r.to_json().dump(2) << "\n";
    return 0;
  }
  out << "subdivided " << o.input << " -> " << o.output << " (" << o.levels << " level"
      << (o.levels == 1 ? "" : "s") << (o.limit ? ", limit positions" : "")
      << (o.triangulate ? ", triangulated" : "") << "):";
  for (const auto& m : r.meshes)
    out << " " << m["vertices"].get<std::size_t>() << " vertices, " << m["faces"].get<std::size_t>()
        << " faces (" << m["scheme"].get<std::string>() << ")";
  out << "\n";
  return 0;
}

int cmd_inspect(const std::string& path, bool json, std::ostream& out, std::ostream&) {
  const AssetInspection r = inspect_file(path);
  if (json) {
    out << r.to_json().dump(2) << "\n";
    return 0;
  }
  out << path << " (" << r.format << ", " << r.cages.size() << " cage"
      << (r.cages.size() == 1 ? "" : "s") << ")\n";
  for (const CageInspection& c : r.cages) {
    out << "  cage " << c.label << ": " << c.topology << ", " << c.components << " component(s)\n"
        << "  scheme " << scheme_name(c.scheme)
        << (c.scheme_given ? "" : " (not given by the file: embed's choice)") << ", boundary "
        << boundary_name(c.boundary) << ", " << c.creases << " creases, " << c.corners
        << " corners, " << c.holes << " holes\n"
        << (c.non_manifold.is_null()
                ? std::string()
                : "  non-manifold: " + c.non_manifold["text"].get<std::string>() + "\n")
        << "  capacity: " << c.coefficients << " coefficients; up to " << c.max_bits_rate_1_3
        << " bits at rate 1/3, " << c.max_bits_rate_1_2 << " at rate 1/2\n"
        << "  symmetry: " << c.symmetry_text << "\n"
        << "  lowest eigenvalues:";
    for (double e : c.eigenvalues) out << " " << fmt(e, 4);
    out << "\n  amplitudes:";
    for (double a : c.amplitudes) out << " " << fmt(a, 3);
    out << "\n";
  }
  for (const std::string& n : r.notes) out << "  note: " << n << "\n";
  return 0;
}

int cmd_distortion(const std::string& a, const std::string& b, int level, bool json,
                   std::ostream& out, std::ostream&) {
  const DistortionReport r = distortion_between(a, b, level);
  if (json) {
    out << r.to_json().dump(2) << "\n";
    return 0;
  }
  for (const CageDistortion& c : r.cages) {
    const Distortion& d = c.distortion;
    out << "distortion of " << b << " from " << a;
    if (r.cages.size() > 1) out << ", cage " << c.label;
    out << " (" << c.method << "), fraction of the bbox's largest side:\n"
        << "  L1 " << sci(d.l1) << "  L2 " << sci(d.l2) << "  Linf " << sci(d.linf) << "  ("
        << d.samples << " samples)\n";
  }
  return 0;
}

int cmd_convert(const std::string& in, const std::string& out_path, bool json, std::ostream& out,
                std::ostream& err) {
  protect_file(in, kInputRole);
  const ConvertReport r = convert_file(in, out_path);
  if (r.tags_dropped)
    err << "cagemark: warning: " << r.format
        << " cannot store subdivision tags; creases, corners and holes are dropped\n";
  if (json)
    out << nlohmann::json{{"input", r.input},
                          {"output", r.output},
                          {"format", r.format},
                          {"cages", r.cages},
                          {"files", r.files.size()}}
               .dump(2)
        << "\n";
  else
    out << "converted " << r.input << " -> " << r.output << " (" << r.format << ", " << r.cages
        << " cage" << (r.cages == 1 ? "" : "s") << ")\n";
  return 0;
}

int cmd_bench_draco(const BenchDracoArgs& a, std::ostream& out, std::ostream& err) {
  for (const std::string& asset : a.assets) protect_file(asset, kInputRole);
  DracoSweepConfig cfg;
  cfg.assets = a.assets;
  cfg.trials = a.trials;
  cfg.seed = a.seed;
  cfg.jobs = a.jobs;
  cfg.bits = a.bits;
  cfg.alpha = a.alpha;
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) throw OutputError("cannot create folder '" + a.out_dir + "': " + ec.message());
  const bool tty = ::isatty(2);
  DracoSweepResult r = run_draco_sweep(cfg, [&](std::size_t done, std::size_t total) {
    if (tty) err << "\rbench-draco: " << done << "/" << total << " cages" << std::flush;
  });
  if (tty) err << "\n";
  write_file_atomic(a.out_dir + "/draco_sweep.csv", draco_sweep_csv(r));
  write_file_atomic(a.out_dir + "/draco_summary.csv", draco_summary_csv(r));
  write_file_atomic(a.out_dir + "/draco_summary.md", draco_summary_markdown(r));
  std::vector<std::pair<std::string, std::string>> cages;
  for (const DracoSweepSummary& m : r.summary)
    if (std::find(cages.begin(), cages.end(), std::make_pair(m.asset, m.cage)) == cages.end())
      cages.emplace_back(m.asset, m.cage);
  for (const auto& [asset, cage] : cages) {
    std::string name = std::filesystem::path(asset).stem().string() + "_" + cage;
    for (char& c : name)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
    write_file_atomic(a.out_dir + "/" + name + ".svg", draco_sweep_svg(r, asset, cage));
  }
  out << "wrote " << a.out_dir << "/draco_sweep.csv, draco_summary.csv, draco_summary.md and "
      << cages.size() << " SVG figures (" << r.rows.size() << " rows, " << cfg.trials
      << " trials each)\n"
      << draco_summary_markdown(r);
  for (const std::string& s : r.skipped) out << "skipped " << s << "\n";
  return 0;
}

}  // namespace cagemark
