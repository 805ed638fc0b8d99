#include "commands.h"

#include <cstdio>
#include <iomanip>
#include <sstream>

#include "attacks/attacks.h"
#include "core/error.h"
#include "core/file_io.h"
#include "formats/cage_io.h"
#include "metrics/distortion.h"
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
    }
  }
  return r.detected ? 0 : static_cast<int>(ExitCode::NotDetected);
}

int cmd_attack(const AttackArgs& a, std::ostream& out, std::ostream&) {
  if (a.steps.empty())
    throw UsageError("attack needs at least one of --noise, --noise-sym, --scale, --quantize, "
                     "--similarity, --reorder");
  if (same_file(a.input, a.output))
    throw UsageError("output '" + a.output + "' is the input file; cagemark never overwrites its input");
  CageDocument doc = read_cage(a.input);
  Topology topo = doc.cage.topology;
  Positions p = doc.cage.positions;
  DetRng rng(a.seed);
  bool relabelled = false;
  nlohmann::json applied = nlohmann::json::array();
  for (const AttackStep& s : a.steps) {
    switch (s.kind) {
      case AttackStep::Noise:
        p = noise_paper(p, s.value, rng);
        applied.push_back({{"noise", s.value}});
        break;
      case AttackStep::NoiseSym:
        p = noise_symmetric(p, s.value, rng);
        applied.push_back({{"noise_sym", s.value}});
        break;
      case AttackStep::Scale:
        p = scale_axes(p, s.value, rng);
        applied.push_back({{"scale", s.value}});
        break;
      case AttackStep::Quantize:
        p = quantize(p, static_cast<int>(s.value));
        applied.push_back({{"quantize", static_cast<int>(s.value)}});
        break;
      case AttackStep::Similarity: {
        Similarity t = random_similarity(rng, bounding_box(p).largest_side());
        p = t.apply(p);
        applied.push_back({{"similarity", {{"scale", t.s}}}});
        break;
      }
      case AttackStep::Reorder: {
        Reordered r = reorder(topo, p, rng);
        topo = r.topology;
        p = r.positions;
        relabelled = true;
        applied.push_back({{"reorder", true}});
        break;
      }
    }
  }
  const CageFormat out_format = format_from_path(a.output, "");
  std::string bytes;
  if (!relabelled && out_format == doc.format) {
    bytes = rewrite_positions(doc, p);
  } else {
    Cage c = doc.cage;
    c.topology = topo;
    c.positions = p;
    if (relabelled) c.tags = SubdivTags{};  // tags index the old labels; an attacker drops them
    c.tags.scheme = doc.cage.tags.scheme;
    bytes = serialize_cage(c, out_format);
  }
  write_file_atomic(a.output, bytes);
  if (a.json)
    out << nlohmann::json{{"output", a.output}, {"attacks", applied}, {"seed", a.seed}}.dump(2) << "\n";
  else
    out << "attacked " << a.input << " -> " << a.output << " (" << applied.dump() << ", seed "
        << a.seed << ")\n";
  return 0;
}

int cmd_inspect(const std::string& path, bool json, std::ostream& out, std::ostream&) {
  CageDocument doc = read_cage(path);
  const Cage& c = doc.cage;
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
  nlohmann::json j;
  j["path"] = path;
  j["format"] = format_name(doc.format);
  j["cages"] = nlohmann::json::array();
  nlohmann::json cj;
  cj["name"] = c.name;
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
  if (json) {
    out << j.dump(2) << "\n";
    return 0;
  }
  out << path << " (" << format_name(doc.format) << ")\n"
      << "  cage '" << c.name << "': " << describe(c.topology) << ", " << null_dim
      << " component(s)\n"
      << "  scheme " << scheme_name(c.tags.scheme) << (c.tags.scheme_given ? "" : " (not given by the file)")
      << ", boundary " << boundary_name(c.tags.boundary) << ", " << c.tags.creases.size()
      << " creases, " << c.tags.corners.size() << " corners, " << c.tags.holes.size() << " holes\n"
      << "  capacity: " << available << " coefficients; up to " << max_bits(3)
      << " bits at rate 1/3, " << max_bits(2) << " at rate 1/2\n"
      << "  lowest eigenvalues:";
  for (double e : eig) out << " " << fmt(e, 4);
  out << "\n  amplitudes:";
  for (double a : amp) out << " " << fmt(a, 3);
  out << "\n";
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
  CageDocument doc = read_cage(in);
  const CageFormat f = format_from_path(out_path, "");
  if (!format_keeps_tags(f) && (!doc.cage.tags.creases.empty() || !doc.cage.tags.corners.empty() ||
                                !doc.cage.tags.holes.empty()))
    err << "cagemark: warning: " << format_name(f)
        << " cannot store subdivision tags; creases, corners and holes are dropped\n";
  const std::string bytes = f == doc.format ? doc.source : serialize_cage(doc.cage, f);
  write_file_atomic(out_path, bytes);
  if (json)
    out << nlohmann::json{{"input", in}, {"output", out_path}, {"format", format_name(f)}}.dump(2) << "\n";
  else
    out << "converted " << in << " -> " << out_path << " (" << format_name(f) << ")\n";
  return 0;
}

}  // namespace cagemark
