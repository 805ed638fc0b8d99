#include "commands.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "attacks/attacks.h"
#include "attacks/tessellate.h"
#include "core/error.h"
#include "core/file_io.h"
#include "formats/asset.h"
#include "formats/cage_io.h"
#include "formats/draco/draco_attack.h"
#include "metrics/distortion.h"
#include "robustness/draco_sweep.h"
#include "spectral/basis.h"
#include "watermark/plan.h"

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
  const auto& c = r.cages.at(0);
  out << "marked " << o.input << " -> " << r.output << "\n"
      << "  cage: " << c["vertices"].get<std::size_t>() << " vertices, "
      << c["faces"].get<std::size_t>() << " faces, scheme " << c["scheme"].get<std::string>()
      << "\n"
      << "  code: " << o.watermark.bits << " bits, rate " << c["rate"].get<std::string>() << ", "
      << c["code_length"].get<std::size_t>() << " coded bits on "
      << c["coefficients_used"].get<std::size_t>() << " coefficients per axis ("
      << c["copies"].get<std::size_t>() << " copies), T = " << c["T"].get<std::size_t>()
      << ", " << c["solver"].get<std::string>() << " basis\n";
  if (c.contains("distortion"))
    out << "  distortion (limit surface, level " << c["distortion"]["level"].get<int>()
        << ", fraction of bbox): L1 " << sci(c["distortion"]["l1"].get<double>()) << ", L2 "
        << sci(c["distortion"]["l2"].get<double>()) << ", Linf "
        << sci(c["distortion"]["linf"].get<double>()) << "\n";
  out << "  record: " << r.record << "\n"
      << "  time: " << fmt(r.timings_ms.at("total"), 3) << " ms\n";
  return 0;
}

int cmd_verify(const VerifyOptions& o, bool json, std::ostream& out, std::ostream&) {
  VerifyReport r = verify_file(o);
  if (json) {
    out << r.to_json().dump(2) << "\n";
  } else {
    out << (r.detected ? "DETECTED" : "NOT DETECTED") << "  " << o.suspect << "\n";
    if (!r.reason.empty()) out << "  " << r.reason << "\n";
    for (const std::string& n : r.notes) out << "  note: " << n << "\n";
    if (r.signed_time.is_object())
      out << "  record signed time: "
          << (r.signed_time["time"].is_string() ? r.signed_time["time"].get<std::string>() : std::string("none")) << " ("
          << r.signed_time["note"].get<std::string>() << ")\n";
    for (const CageVerdict& c : r.cages) {
      out << "  cage " << c.cage_index << " (" << c.cage_name << "): ";
      if (c.correspondence == "none") {
        out << "no correspondence: " << c.reason << "\n";
        continue;
      }
      const Extraction& e = c.extraction;
      out << e.bits_matched << "/" << e.bits_total << " bits, correlation "
          << fmt(e.correlation, 4) << "%, false-alarm probability "
          << sci(e.false_alarm_probability) << " (threshold " << sci(r.threshold) << ")\n"
          << "    decoded message " << bits_to_hex(e.decoded) << ", expected "
          << bits_to_hex(c.expected) << ", correspondence " << c.correspondence
          << ", mark strength " << fmt(e.mark_strength, 3) << "\n";
      if (c.synchronisation.is_object()) {
        const auto& sj = c.synchronisation;
        const auto& res = sj["residuals"];
        out << "    synchronisation: level " << sj["level"].get<std::string>() << " ("
            << sj["mode"].get<std::string>() << "), " << sj["iterations"].get<int>() << " iterations, residual "
            << (res.empty() ? std::string("-") : sci(res.back().get<double>())) << " of the bbox, "
            << fmt(sj["timings_ms"]["total"].get<double>(), 3) << " ms\n";
      }
    }
    if (!r.cages.empty()) out << "  note: " << kFalseAlarmAssumption << "\n";
  }
  return r.detected ? 0 : static_cast<int>(ExitCode::NotDetected);
}

namespace {

/// Writes every file of an asset (the output and its sibling files, e.g. a glTF's .bin).
void write_files(const std::vector<WrittenFile>& files) {
  for (const WrittenFile& f : files) write_file_atomic(f.path, f.bytes);
}

}  // namespace

int cmd_attack(const AttackArgs& a, std::ostream& out, std::ostream&) {
  if (a.steps.empty())
    throw UsageError("attack needs at least one of --noise, --noise-sym, --scale, --quantize, "
                     "--similarity, --reorder, --draco, --subdivide, --triangulate, --simplify, "
                     "--simplify-to, --smooth, --remesh");
  if (same_file(a.input, a.output))
    throw UsageError("output '" + a.output + "' is the input file; cagemark never overwrites its input");
  (void)asset_format_from_path(a.output, "");  // refuse an unknown output extension before any work
  std::unique_ptr<Asset> asset = read_asset(a.input);
  // --subdivide uses each cage's scheme, resolved as embed resolved it (resolve_default_scheme).
  for (AssetMesh& m : asset->meshes) resolve_default_scheme(m.cage);
  // Every cage of the asset takes the chain, in mesh order, from one random stream.
  std::vector<Topology> topo;
  std::vector<Positions> pos;
  for (const AssetMesh& m : asset->meshes) {
    topo.push_back(m.cage.topology);
    pos.push_back(m.cage.positions);
  }
  DetRng rng(a.seed);
  bool relabelled = false;
  std::vector<bool> retopo(pos.size(), false);  // connectivity changed: the tags no longer apply
  // Mesh i as a Cage for the connectivity attacks; after any relabelling only its scheme and
  // boundary rule still hold.
  auto current = [&](std::size_t i) {
    Cage c = asset->meshes[i].cage;
    c.topology = topo[i];
    c.positions = pos[i];
    if (retopo[i]) {
      SubdivTags t;
      t.scheme = c.tags.scheme;
      t.scheme_given = c.tags.scheme_given;
      t.boundary = c.tags.boundary;
      c.tags = t;
    }
    return c;
  };
  auto take = [&](std::size_t i, Cage c) {
    topo[i] = std::move(c.topology);
    pos[i] = std::move(c.positions);
    retopo[i] = true;
    relabelled = true;
  };
  nlohmann::json applied = nlohmann::json::array();
  for (const AttackStep& s : a.steps) {
    for (std::size_t i = 0; i < pos.size(); ++i) {
      Positions& p = pos[i];
      switch (s.kind) {
        case AttackStep::Subdivide: take(i, subdivide_mesh(current(i), static_cast<int>(s.value))); break;
        case AttackStep::Triangulate: take(i, triangulate_mesh(current(i))); break;
        case AttackStep::Simplify:
          take(i, simplify_mesh(current(i), std::max<std::size_t>(4, static_cast<std::size_t>(
                                                                      std::llround(s.value * static_cast<double>(p.rows()))))));
          break;
        case AttackStep::SimplifyTo: take(i, simplify_mesh(current(i), static_cast<std::size_t>(s.value))); break;
        case AttackStep::Smooth: take(i, smooth_mesh(current(i), static_cast<int>(s.value))); break;
        case AttackStep::Remesh: take(i, remesh_mesh(current(i))); break;
        case AttackStep::Noise: p = noise_paper(p, s.value, rng); break;
        case AttackStep::NoiseSym: p = noise_symmetric(p, s.value, rng); break;
        case AttackStep::Scale: p = scale_axes(p, s.value, rng); break;
        case AttackStep::Quantize: p = quantize(p, static_cast<int>(s.value)); break;
        case AttackStep::Similarity: {
          Similarity t = random_similarity(rng, bounding_box(p).largest_side());
          p = t.apply(p);
          if (i == 0) applied.push_back({{"similarity", {{"scale", t.s}}}});
          break;
        }
        case AttackStep::Reorder: {
          Reordered r = reorder(topo[i], p, rng);
          topo[i] = r.topology;
          p = r.positions;
          relabelled = true;
          break;
        }
        case AttackStep::Draco: {
          DracoRoundTrip r = draco_roundtrip(topo[i], p, static_cast<int>(s.value));
          topo[i] = std::move(r.topology);
          p = std::move(r.positions);
          relabelled = true;
          break;
        }
      }
    }
    switch (s.kind) {
      case AttackStep::Noise: applied.push_back({{"noise", s.value}}); break;
      case AttackStep::NoiseSym: applied.push_back({{"noise_sym", s.value}}); break;
      case AttackStep::Scale: applied.push_back({{"scale", s.value}}); break;
      case AttackStep::Quantize: applied.push_back({{"quantize", static_cast<int>(s.value)}}); break;
      case AttackStep::Similarity: break;
      case AttackStep::Reorder: applied.push_back({{"reorder", true}}); break;
      case AttackStep::Draco: applied.push_back({{"draco", static_cast<int>(s.value)}}); break;
      case AttackStep::Subdivide: applied.push_back({{"subdivide", static_cast<int>(s.value)}}); break;
      case AttackStep::Triangulate: applied.push_back({{"triangulate", true}}); break;
      case AttackStep::Simplify: applied.push_back({{"simplify", s.value}}); break;
      case AttackStep::SimplifyTo: applied.push_back({{"simplify_to", static_cast<std::size_t>(s.value)}}); break;
      case AttackStep::Smooth: applied.push_back({{"smooth", static_cast<int>(s.value)}}); break;
      case AttackStep::Remesh:
        applied.push_back({{"remesh", {{"target_edge", "mean edge length"}, {"iterations", 5}}}});
        break;
    }
  }
  if (!relabelled) {
    // Same connectivity: the asset's own writer keeps every byte but the coordinates.
    write_files(write_asset_as(*asset, a.output, pos, {}));
  } else {
    std::vector<Cage> cages;
    for (std::size_t i = 0; i < pos.size(); ++i) {
      Cage c = asset->meshes[i].cage;
      c.topology = topo[i];
      c.positions = pos[i];
      c.tags = SubdivTags{};  // tags index the old labels; an attacker drops them
      c.tags.scheme = asset->meshes[i].cage.tags.scheme;
      cages.push_back(std::move(c));
    }
    write_files(serialize_asset(cages, asset_format_from_path(a.output, ""), a.output));
  }
  if (a.json)
    out << nlohmann::json{{"output", a.output}, {"attacks", applied}, {"seed", a.seed}}.dump(2) << "\n";
  else
    out << "attacked " << a.input << " -> " << a.output << " (" << applied.dump() << ", seed "
        << a.seed << ")\n";
  return 0;
}

int cmd_subdivide(const SubdivideArgs& a, std::ostream& out, std::ostream&) {
  if (same_file(a.input, a.output))
    throw UsageError("output '" + a.output + "' is the input file; cagemark never overwrites its input");
  const AssetFormat f = asset_format_from_path(a.output, "");
  std::unique_ptr<Asset> asset = read_asset(a.input);
  std::vector<Cage> cages;
  nlohmann::json meshes = nlohmann::json::array();
  for (AssetMesh& m : asset->meshes) {
    resolve_default_scheme(m.cage);  // as embed did: an all-triangle cage with no scheme is Loop
    Cage c = subdivide_mesh(m.cage, a.levels, a.limit);
    if (a.triangulate) c = triangulate_mesh(c);
    meshes.push_back({{"name", c.name}, {"vertices", c.num_vertices()}, {"faces", c.topology.num_faces()},
                      {"scheme", scheme_name(m.cage.tags.scheme)}});
    cages.push_back(std::move(c));
  }
  write_files(serialize_asset(cages, f, a.output));
  if (a.json) {
    out << nlohmann::json{{"output", a.output}, {"levels", a.levels}, {"limit", a.limit},
                          {"triangulate", a.triangulate}, {"meshes", meshes}}
               .dump(2)
        << "\n";
  } else {
    out << "subdivided " << a.input << " -> " << a.output << " (" << a.levels << " level"
        << (a.levels == 1 ? "" : "s") << (a.limit ? ", limit positions" : "")
        << (a.triangulate ? ", triangulated" : "") << "):";
    for (const auto& m : meshes)
      out << " " << m["vertices"].get<std::size_t>() << " vertices, " << m["faces"].get<std::size_t>() << " faces ("
          << m["scheme"].get<std::string>() << ")";
    out << "\n";
  }
  return 0;
}

int cmd_inspect(const std::string& path, bool json, std::ostream& out, std::ostream&) {
  std::unique_ptr<Asset> asset = read_asset(path);
  nlohmann::json j;
  j["path"] = path;
  j["format"] = asset_format_name(asset->format);
  j["cages"] = nlohmann::json::array();
  std::ostringstream text;
  text << path << " (" << asset_format_name(asset->format) << ", " << asset->meshes.size()
       << " cage" << (asset->meshes.size() == 1 ? "" : "s") << ")\n";
  for (const AssetMesh& m : asset->meshes) {
    const Cage& c = m.cage;
    const std::size_t n = c.num_vertices();
    const std::size_t null_dim = connected_components(c.topology);
    const std::size_t available = n > null_dim ? n - null_dim : 0;
    // Spectrum summary: the lowest eigenvalues and amplitudes (Eq. 6) of the normalised cage.
    const std::size_t show = std::min<std::size_t>(available, 16);
    SpectralBasis b = compute_basis(c.topology, show);
    Eigen::MatrixXd coef = coefficients(b, normalise(c.positions, normalisation_of(c.positions)));
    std::vector<double> eig, amp;
    for (std::size_t i = null_dim; i < null_dim + show && i < b.size(); ++i) {
      eig.push_back(b.eigenvalues(static_cast<Eigen::Index>(i)));
      amp.push_back(coef.row(static_cast<Eigen::Index>(i)).norm());
    }
    std::size_t tri = 0, quad = 0, ngon = 0;
    for (auto s : c.topology.face_sizes) (s == 3 ? tri : s == 4 ? quad : ngon)++;
    auto max_bits = [&](int rate) -> std::size_t {
      // largest k with (k + K - 1) * rate <= available, K = 3
      if (available < static_cast<std::size_t>(3 * rate)) return 0;
      return std::min<std::size_t>(64, available / static_cast<std::size_t>(rate) - 2);
    };
    const BoundingBox bb = bounding_box(c.positions);
    nlohmann::json cj;
    cj["name"] = c.name;
    cj["label"] = m.label;
    cj["where"] = m.where;
    cj["vertices"] = n;
    cj["faces"] = c.topology.num_faces();
    cj["face_types"] = {{"triangles", tri}, {"quads", quad}, {"ngons", ngon}};
    cj["edges"] = unique_edges(c.topology).size();
    cj["components"] = null_dim;
    cj["scheme"] = scheme_name(c.tags.scheme);
    cj["scheme_given"] = c.tags.scheme_given;
    cj["boundary_interpolation"] = boundary_name(c.tags.boundary);
    cj["creases"] = c.tags.creases.size();
    cj["corners"] = c.tags.corners.size();
    cj["holes"] = c.tags.holes.size();
    cj["bbox"] = {{"min", {bb.min.x(), bb.min.y(), bb.min.z()}}, {"max", {bb.max.x(), bb.max.y(), bb.max.z()}}};
    cj["spectrum"] = {{"eigenvalues", eig}, {"amplitudes", amp}};
    cj["capacity"] = {{"coefficients", available},
                      {"max_bits_rate_1_2", max_bits(2)},
                      {"max_bits_rate_1_3", max_bits(3)},
                      {"vertices_needed_32_bits_rate_1_2", coefficients_needed(32, 2, 3) + null_dim},
                      {"vertices_needed_32_bits_rate_1_3", coefficients_needed(32, 3, 3) + null_dim}};
    j["cages"].push_back(cj);
    text << "  cage " << m.label << ": " << describe(c.topology) << ", " << null_dim
         << " component(s)\n"
         << "  scheme " << scheme_name(c.tags.scheme) << (c.tags.scheme_given ? "" : " (not given by the file)")
         << ", boundary " << boundary_name(c.tags.boundary) << ", " << c.tags.creases.size()
         << " creases, " << c.tags.corners.size() << " corners, " << c.tags.holes.size() << " holes\n"
         << "  capacity: " << available << " coefficients; up to " << max_bits(3)
         << " bits at rate 1/3, " << max_bits(2) << " at rate 1/2\n"
         << "  lowest eigenvalues:";
    for (double e : eig) text << " " << fmt(e, 4);
    text << "\n  amplitudes:";
    for (double a : amp) text << " " << fmt(a, 3);
    text << "\n";
  }
  if (json) out << j.dump(2) << "\n";
  else out << text.str();
  return 0;
}

int cmd_distortion(const std::string& a, const std::string& b, int level, bool json,
                   std::ostream& out, std::ostream&) {
  CageDocument da = read_cage(a), db = read_cage(b);
  Distortion d;
  std::string how;
  if (da.cage.topology == db.cage.topology) {
    d = surface_distortion(da.cage, db.cage.positions, level);
    how = "limit surfaces (subdivision level " + std::to_string(level) + ")";
  } else {
    d = mesh_distance(db.cage.topology, db.cage.positions, da.cage.topology, da.cage.positions);
    how = "vertices of B to the surface of A (different topologies)";
  }
  if (json) {
    out << nlohmann::json{{"l1", d.l1}, {"l2", d.l2}, {"linf", d.linf}, {"level", d.level},
                          {"samples", d.samples}, {"method", how}}
               .dump(2)
        << "\n";
  } else {
    out << "distortion of " << b << " from " << a << " (" << how
        << "), fraction of the bbox's largest side:\n"
        << "  L1 " << sci(d.l1) << "  L2 " << sci(d.l2) << "  Linf " << sci(d.linf) << "  ("
        << d.samples << " samples)\n";
  }
  return 0;
}

int cmd_convert(const std::string& in, const std::string& out_path, bool json, std::ostream& out,
                std::ostream& err) {
  if (same_file(in, out_path))
    throw UsageError("output '" + out_path + "' is the input file; cagemark never overwrites its input");
  const AssetFormat f = asset_format_from_path(out_path, "");
  std::unique_ptr<Asset> asset = read_asset(in);
  // Only OBJ and USDA carry subdivision tags; say so before they are lost.
  bool tagged = false;
  for (const AssetMesh& m : asset->meshes)
    tagged = tagged || !m.cage.tags.creases.empty() || !m.cage.tags.corners.empty() ||
             !m.cage.tags.holes.empty();
  if (tagged && f != AssetFormat::Obj && f != AssetFormat::Usda && f != asset->format)
    err << "cagemark: warning: " << asset_format_name(f)
        << " cannot store subdivision tags; creases, corners and holes are dropped\n";
  const std::vector<WrittenFile> files = write_asset_as(*asset, out_path, {}, {});
  write_files(files);
  if (json)
    out << nlohmann::json{{"input", in}, {"output", out_path}, {"format", asset_format_name(f)},
                          {"cages", asset->meshes.size()}, {"files", files.size()}}.dump(2) << "\n";
  else
    out << "converted " << in << " -> " << out_path << " (" << asset_format_name(f) << ", "
        << asset->meshes.size() << " cage" << (asset->meshes.size() == 1 ? "" : "s") << ")\n";
  return 0;
}

int cmd_bench_draco(const BenchDracoArgs& a, std::ostream& out, std::ostream& err) {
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
      cages.push_back({m.asset, m.cage});
  for (const auto& [asset, cage] : cages) {
    std::string name = std::filesystem::path(asset).stem().string() + "_" + cage;
    for (char& c : name)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
    write_file_atomic(a.out_dir + "/" + name + ".svg", draco_sweep_svg(r, asset, cage));
  }
  out << "wrote " << a.out_dir << "/draco_sweep.csv, draco_summary.csv, draco_summary.md and "
      << cages.size() << " SVG figures (" << r.rows.size() << " rows, " << cfg.trials << " trials each)\n"
      << draco_summary_markdown(r);
  for (const std::string& s : r.skipped) out << "skipped " << s << "\n";
  return 0;
}

}  // namespace cagemark
