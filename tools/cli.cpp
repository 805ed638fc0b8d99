// The only translation unit that includes CLI11 (9.7 s to compile): flags -> options structs.
#include "cli.h"

#include <CLI/CLI.hpp>
#include <sstream>

#include "commands.h"
#include "core/error.h"
#include "core/version.h"
#include "key.h"
#include "limit_options.h"
#include "bench_command.h"
#include "bulk_commands.h"
#include "evidence_cli.h"

namespace cagemark {

namespace {

const char* kExitCodes =
    "Exit codes: 0 success (verify: mark detected), 1 verify: no mark detected, 2 usage error,\n"
    "3 bad input file or cage, 4 bad/tampered/foreign record, 5 cage too small for the payload,\n"
    "6 output could not be written, 7 internal error.";

const char* kKeyHelp =
    "File holding the secret key (>= 16 bytes; trailing newline ignored). Without it the key is "
    "read from the CAGEMARK_KEY environment variable. Keys are never accepted as plain "
    "command-line values, never logged and never written into records.";

int parse_rate(const std::string& s) {
  if (s == "1/2" || s == "2") return 2;
  if (s == "1/3" || s == "3") return 3;
  if (s == "auto") return 0;
  throw UsageError("--rate must be 1/2, 1/3 or auto, got '" + s + "'");
}

std::vector<std::uint32_t> parse_generators(const std::string& s) {
  std::vector<std::uint32_t> g;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    unsigned long v = 0;
    try {
      v = std::stoul(item, &used, 8);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != item.size())
      throw UsageError("--generators takes octal polynomials separated by commas, e.g. 7,5; got '" + s + "'");
    g.push_back(static_cast<std::uint32_t>(v));
  }
  return g;
}

SpectralOptions::Solver parse_solver(const std::string& s) {
  if (s == "auto") return SpectralOptions::Solver::Auto;
  if (s == "dense") return SpectralOptions::Solver::Dense;
  if (s == "sparse") return SpectralOptions::Solver::Sparse;
  throw UsageError("--solver must be auto, dense or sparse");
}

}  // namespace

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CLI::App app{"cagemark " + std::string(tool_version()) +
               " — robust, invisible ownership watermarks in subdivision-surface control cages\n"
               "(Lavoué, Denis, Dupont: Subdivision surface watermarking, Computers & Graphics 2007).\n"
               "Embed a mark, keep the private reference record, verify suspects later.\n" +
               std::string(kExitCodes),
               "cagemark"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(tool_version()));
  app.footer(
      "Formats (by extension, or by magic bytes when the extension lies): glTF 2.0 .gltf/.glb\n"
      "(also KHR_draco_mesh_compression, KHR_mesh_quantization, FB_ngon_encoding), Draco .drc,\n"
      "OBJ (with OpenSubdiv `t crease/corner/hole` tags), OFF, PLY, USD ASCII .usda.\n"
      "The key comes from --key-file PATH or the CAGEMARK_KEY environment variable, never argv.\n"
      "CAGEMARK_HEAP=default runs with the C library's allocator defaults (by default freed\n"
      "memory is kept and the heap asks for transparent huge pages: faster, the same output).\n\n"
      "Typical use:\n"
      "  cagemark embed asset.glb marked.glb --message ACME --key-file my.key   # + marked.glb.cagemark.json\n"
      "  cagemark verify suspect.glb --record marked.glb.cagemark.json --key-file my.key\n"
      "  cagemark embed assets/ out/ --registry reg.db --recipient studio-7 --key-file my.key\n"
      "  cagemark verify suspects/ --registry reg.db --key-file my.key --jsonl --jobs 2\n\n"
      "Run `cagemark COMMAND --help` for each command's flags and defaults.");

  // ---- embed ----
  EmbedOptions eo;
  std::string e_message, e_rate = "auto", e_generators, e_scheme, e_solver = "auto", e_key;
  std::string e_modulation = "lff", e_code = "conv";
  bool e_json = false, e_paper = false, e_no_spread = false, e_no_scramble = false,
       e_no_distortion = false, e_no_self_check = false;
  auto* embed = app.add_subcommand("embed", "Hide a message in a cage and write the marked asset plus its reference record");
  embed->add_option("input", eo.input, "Asset to mark: .obj (OpenSubdiv tags), .off, .ply, .gltf, .glb (plain, Draco, quantized), .drc, .usda; every cage large enough gets a mark")->required();
  embed->add_option("output", eo.output, "Marked cage to write (format from its extension; same format keeps every byte but the coordinates)")->required();
  embed->add_option("--message,-m", e_message, "Message: text (its UTF-8 bytes) or hex as hex:0123abcd / 0x0123abcd; left-padded with zero bits to --bits (a folder: for every asset)");
  embed->add_option("--bits,-k", eo.watermark.bits, "Payload size k in bits, 1..64")->default_val(32)->check(CLI::Range(1, 64));
  embed->add_option("--strength,-a", eo.watermark.alpha, "Strength alpha, as a fraction of the bounding box's largest side (paper: 0.005)")->default_val(kDefaultAlpha)->check(CLI::Range(0.0, 1.0));
  embed->add_option("--threshold,-T", eo.watermark.T, "LFF threshold T (Eq. 10): coefficients below T get a linearly rising strength; 0 = n/10")->default_val(0);
  embed->add_option("--modulation", e_modulation, "lff (paper Eq. 9-10) or simple (additive, Eq. 7, the Ohbuchi baseline)")->default_val("lff")->check(CLI::IsMember({"lff", "simple"}));
  embed->add_option("--code", e_code, "conv (convolutional + soft Viterbi) or repetition (the baseline)")->default_val("conv")->check(CLI::IsMember({"conv", "repetition"}));
  embed->add_option("--rate", e_rate, "Code rate 1/2 or 1/3; auto = 1/3 when the cage has room, else 1/2")->default_val("auto");
  embed->add_option("--generators", e_generators, "Octal generator polynomials, comma-separated (default 7,5 at rate 1/2, 5,7,7 at 1/3; e.g. 171,133 with -K 7)");
  embed->add_option("--constraint-length,-K", eo.watermark.constraint_length, "Constraint length K (default 3, as the paper)")->default_val(0);
  embed->add_option("--record,-r", eo.record, "Reference record path (default OUTPUT.cagemark.json)");
  embed->add_option("--scheme", e_scheme, "Override the subdivision scheme: catmull-clark, loop or bilinear (default: from the file; else loop for all-triangle cages, catmull-clark otherwise)");
  embed->add_option("--solver", e_solver, "Eigensolver: auto (dense up to 1500 vertices, else partial shift-invert), dense or sparse")->default_val("auto");
  embed->add_flag("--paper", e_paper, "Run the paper's scheme exactly: no spreading over spare coefficients, no message scrambling, Eq. 19's plain mean");
  embed->add_flag("--no-spread", e_no_spread, "Do not repeat the code word over the cage's spare coefficients");
  embed->add_option("--max-coefficients", eo.watermark.max_coefficients, "Cap on coefficients per axis when spreading (0 = every coefficient of a dense basis; 2 code words up to 2000 vertices, 1 above)")->default_val(0);
  embed->add_flag("--no-scramble", e_no_scramble, "Do not XOR the message with a keyed mask before coding");
  embed->add_flag("--no-distortion", e_no_distortion, "Skip the limit-surface distortion measurement");
  embed->add_option("--distortion-level", eo.distortion_level, "Subdivision level for the distortion measure (-1 = 3 up to 3k vertices, else 1)")->default_val(-1)->check(CLI::Range(-1, 5));
  embed->add_flag("--no-self-check", e_no_self_check, "Do not re-read and verify the output before writing it");
  embed->add_option("--draco-bits", eo.write.draco_bits, "Draco input: re-encode positions with N quantisation bits (default: the input's own)")->check(CLI::Range(1, 30));
  embed->add_flag("--no-draco", eo.write.no_draco, "Draco input: write the marked asset without Draco compression");
  embed->add_option("--key-file", e_key, kKeyHelp);
  embed->add_flag("--json", e_json, "Print a JSON report (record, output, distortion {l1,l2,linf}, cages, timings_ms)");
  BulkEmbedArgs eb;  // batch embed: INPUT and OUTPUT are folders (docs/bulk.md)
  embed->add_option("--registry", eb.registry, "Registry (SQLite) to add the record(s) to; created when missing");
  embed->add_option("--files-from", eb.files_from, "Mark only the files listed (one per line, relative to INPUT; - = stdin)");
  embed->add_option("--messages", eb.messages_csv, "CSV of relative path,message[,recipient] per asset");
  embed->add_option("--recipient", eb.recipient, "Derive each asset's message from this recipient id (keyed PRF, docs/bulk.md)");
  embed->add_flag("--fail-on-marked", eb.fail_on_marked, "Refuse (and fail on) assets that already carry a recorded mark instead of skipping them");
  embed->add_flag("--sidecars", eb.sidecars, "Folder batch: also keep OUTPUT.cagemark.json next to each marked asset");
  embed->add_flag("--no-mark-check", eb.no_mark_check, "Folder batch: detect already-marked inputs by hash only (skip verifying them against the registry)");
  embed->add_flag("--no-copy", eb.no_copy, "Folder batch: do not copy files that are not assets (textures, buffers) to OUTPUT");
  embed->add_flag("--jsonl", eb.jsonl, "Folder batch: one JSON line per file");
  embed->add_option("--jobs,-j", eb.jobs, "Folder batch: worker threads (0 = all cores)")->default_val(0);

  // ---- verify ----
  VerifyOptions vo;
  std::string v_align = "affine", v_key, v_solver = "auto";
  bool v_json = false;
  BulkVerifyArgs vb;
  auto* verify = app.add_subcommand("verify", "Check suspects against a reference record or a registry; exit 0 if a mark is detected, 1 if not (3: some suspect unreadable)");
  verify->add_option("suspects", vb.paths, "Suspect assets (any supported format; may be reordered, moved, noised, scaled, quantised); folders are searched recursively");
  verify->add_option("--record,-r", vo.record, "Reference record written by embed");
  verify->add_option("--align", v_align, "Global fit onto the reference once vertices correspond: affine (removes non-uniform scaling; our extension), similarity (pose only), none (paper Sec. 4.3)")->default_val("affine")->check(CLI::IsMember({"affine", "similarity", "none"}));
  verify->add_option("--max-false-alarm", vo.threshold, "Detected when the false-alarm probability is below this")->default_val(kDefaultThreshold);
  verify->add_option("--solver", v_solver, "Eigensolver, as for embed")->default_val("auto");
  verify->add_option("--key-file", v_key, kKeyHelp);
  verify->add_flag("--json", v_json, "Print JSON: detected, message (hex), bits_total, bits_matched, correlation (Eq. 20, %), false_alarm_probability, cages[]");
  verify->add_option("--registry", vb.registry, "Identify each suspect among the records of this registry (asset, recipient)");
  verify->add_option("--files-from", vb.files_from, "Also verify the paths listed in FILE (one per line; - = stdin)");
  verify->add_flag("--jsonl", vb.jsonl, "One JSON line per suspect (schema cagemark-verify-line v1)");
  verify->add_option("--report", vb.report, "Also write an HTML report with distance heat maps (side files in REPORT_files/)");
  verify->add_option("--jobs,-j", vb.jobs, "Worker threads (0 = all cores)")->default_val(0);
  verify->add_option("--shard", vb.shard, "Verify only shard I of N (I/N, 0-based; by a hash of each suspect's path)");
  verify->add_option("--max-candidates", vb.max_candidates, "Registry: candidate assets tried per suspect mesh")->default_val(8)->check(CLI::Range(1, 100000));
  verify->add_flag("--exhaustive", vb.exhaustive, "Registry: try every record of the key, not only the signature index's candidates");

  // ---- attack ----
  AttackArgs aa;
  auto* attack = app.add_subcommand("attack", "Apply attacks to a cage (in command-line order) and write the result");
  attack->add_option("input", aa.input, "Asset to attack (any supported format; every cage)")->required();
  attack->add_option("output", aa.output, "Attacked asset to write (format from the extension)")->required();
  auto* o_noise = attack->add_option("--noise", "Paper Sec. 4.3.1 noise: each coordinate + uniform [0, E] x bbox side")->check(CLI::Range(0.0, 1.0));
  auto* o_noise_sym = attack->add_option("--noise-sym", "Benchmark noise (Wang et al. 2010): each coordinate + uniform [-E, E] x bbox side")->check(CLI::Range(0.0, 1.0));
  auto* o_scale = attack->add_option("--scale", "Non-uniform scaling: each axis x uniform [1-S, 1+S]")->check(CLI::Range(0.0, 0.99));
  auto* o_quant = attack->add_option("--quantize", "Quantise each axis to B bits over its bbox extent")->check(CLI::Range(1, 30));
  auto* o_sim = attack->add_flag("--similarity", "Random rotation, uniform scale in [0.5, 2] and translation");
  auto* o_reorder = attack->add_flag("--reorder", "Random relabelling of vertices, face order and face rotation");
  auto* o_draco = attack->add_option("--draco", "Draco compress + decompress (edgebreaker, Q position bits): triangulated, reordered, duplicates merged")->check(CLI::Range(1, 30));
  auto* o_subdivide = attack->add_option("--subdivide", "N uniform subdivision steps with the cage's scheme and tags (OpenSubdiv); the result has no tags")->check(CLI::Range(1, 6));
  auto* o_triangulate = attack->add_flag("--triangulate", "Split quads along their shorter diagonal, fan n-gons");
  auto* o_simplify = attack->add_option("--simplify", "Quadric simplification (OpenMesh) to a fraction R of the vertices")->check(CLI::Range(0.0, 1.0));
  auto* o_simplify_to = attack->add_option("--simplify-to", "Quadric simplification (OpenMesh) to V vertices")->check(CLI::Range(4, 1 << 30));
  auto* o_smooth = attack->add_option("--smooth", "N iterations of uniform Laplacian smoothing, lambda = 0.5 (borders along themselves)")->check(CLI::Range(0, 10000));
  auto* o_remesh = attack->add_flag("--remesh", "Isotropic remeshing (split/collapse/flip/relax, 5 rounds, projected back) at the mean edge length");
  attack->add_option("--seed", aa.seed, "Seed of the deterministic attack RNG")->default_val(1);
  attack->add_flag("--json", aa.json, "Print a JSON summary");

  // ---- subdivide ----
  SubdivideArgs sa;
  auto* subdivide = app.add_subcommand("subdivide", "Refine every cage with its own scheme and tags (OpenSubdiv: Catmull-Clark, Loop, bilinear; creases, corners, holes) and write the dense mesh");
  subdivide->add_option("input", sa.input, "Cage to subdivide (any supported format)")->required();
  subdivide->add_option("output", sa.output, "Refined mesh to write (format from the extension; no tags)")->required();
  subdivide->add_option("--levels,-l", sa.levels, "Uniform refinement steps")->default_val(2)->check(CLI::Range(1, 6));
  subdivide->add_flag("--limit", sa.limit, "Place every refined vertex on the limit surface");
  subdivide->add_flag("--triangulate", sa.triangulate, "Split the refined quads into triangles (shorter diagonal)");
  subdivide->add_flag("--json", sa.json, "Print JSON: output, levels, meshes[] {vertices, faces}");

  // ---- inspect ----
  std::string i_path;
  bool i_json = false;
  auto* inspect = app.add_subcommand("inspect", "Describe a cage: counts, face types, tags, spectrum, capacity");
  inspect->add_option("input", i_path, "Cage file")->required();
  inspect->add_flag("--json", i_json, "Print JSON");

  // ---- distortion ----
  std::string d_a, d_b;
  int d_level = 3;
  bool d_json = false;
  auto* distortion = app.add_subcommand("distortion", "Distance between two surfaces (paper Table 2: L1, L2, Linf, fraction of bbox)");
  distortion->add_option("original", d_a, "Reference cage")->required();
  distortion->add_option("other", d_b, "Other cage (same topology: limit surfaces are compared)")->required();
  distortion->add_option("--level", d_level, "Subdivision level of both surfaces")->default_val(3)->check(CLI::Range(0, 5));
  distortion->add_flag("--json", d_json, "Print JSON");

  // ---- convert ----
  std::string c_in, c_out;
  bool c_json = false;
  auto* convert = app.add_subcommand("convert", "Convert an asset between formats (.obj/.off/.ply/.gltf/.glb/.drc/.usda; OBJ and USDA keep tags)");
  convert->add_option("input", c_in, "Input cage")->required();
  convert->add_option("output", c_out, "Output path (format from the extension)")->required();
  convert->add_flag("--json", c_json, "Print JSON");

  // ---- bench-draco ----
  BenchDracoArgs bd;
  auto* bench_draco = app.add_subcommand("bench-draco", "Compression sweep: lowest Draco Q (16..4) and KHR_mesh_quantization bits (16..8) at which the mark still decodes 100%, CSV + SVG + Markdown");
  bench_draco->add_option("assets", bd.assets, "Assets to test (glTF/GLB, .drc, OBJ/OFF/PLY, USDA); every cage large enough")->required();
  bench_draco->add_option("--out,-o", bd.out_dir, "Folder for draco_sweep.csv, draco_summary.csv/.md and one SVG per cage")->default_val("results/draco");
  bench_draco->add_option("--trials", bd.trials, "Random messages and keys per cage")->default_val(10)->check(CLI::Range(1, 100000));
  bench_draco->add_option("--seed", bd.seed, "Seed; the results are the same for a seed whatever --jobs")->default_val(2007);
  bench_draco->add_option("--jobs,-j", bd.jobs, "Worker threads (0 = all cores)")->default_val(0);
  bench_draco->add_option("--bits,-k", bd.bits, "Payload bits")->default_val(32)->check(CLI::Range(1, 64));
  bench_draco->add_option("--strength,-a", bd.alpha, "Strength alpha")->default_val(0.005);

  // ---- bench ----
  BenchArgs ba;
  auto* bench = app.add_subcommand("bench", "Robustness bench (paper Figs. 11-13): attacks x strengths x variants, CSV + SVG");
  std::string b_attacks;
  bench->add_option("cages", ba.cages, "Cages to test (OBJ/OFF/PLY)")->required();
  bench->add_option("--out,-o", ba.out_dir, "Folder for robustness.csv, distortion.csv and one SVG per cage and attack")->default_val("results/robustness");
  bench->add_option("--trials", ba.trials, "Random messages and keys per point (paper: 100)")->default_val(100)->check(CLI::Range(1, 100000));
  bench->add_option("--seed", ba.seed, "Seed; the results are the same for a seed whatever --jobs")->default_val(2007);
  bench->add_option("--jobs,-j", ba.jobs, "Worker threads (0 = all cores)")->default_val(0);
  bench->add_option("--attacks", b_attacks, "Comma-separated subset of noise,noise-sym,scale,quantize (default all)");
  bench->add_option("--bits,-k", ba.bits, "Payload bits (paper: 32)")->default_val(32)->check(CLI::Range(1, 64));
  bench->add_option("--strength,-a", ba.alpha, "Strength alpha (paper: 0.005)")->default_val(0.005);

  // ---- registry ----
  std::string r_path, r_dir, r_key;
  std::vector<std::string> r_files;
  bool r_json = false;
  auto* registry = app.add_subcommand("registry", "Records in a registry: list, export as sidecar JSON files, import");
  registry->require_subcommand(1);
  auto* r_list = registry->add_subcommand("list", "List the records (id, key, message, recipient, asset)");
  r_list->add_option("registry", r_path, "Registry file")->required();
  r_list->add_flag("--json", r_json, "Print JSON");
  auto* r_export = registry->add_subcommand("export", "Write every record as DIR/<id>-<asset>.cagemark.json plus registry-index.jsonl");
  r_export->add_option("registry", r_path, "Registry file")->required();
  r_export->add_option("dir", r_dir, "Output folder")->required();
  auto* r_import = registry->add_subcommand("import", "Authenticate record files and add them (created when missing)");
  r_import->add_option("registry", r_path, "Registry file")->required();
  r_import->add_option("files", r_files, "Record files (.cagemark.json)")->required();
  r_import->add_option("--key-file", r_key, kKeyHelp);
  r_import->add_flag("--json", r_json, "Print JSON");

  EvidenceCli evidence(app, eo, vo);  // keygen, record, timestamp, registry check, dispute

  // Hostile-input limits (core/limits.h): the same flags on every command.
  Limits lim = limits();
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    add_limit_options(*sub, lim);

  std::vector<std::string> rev(args.rbegin(), args.rend() - (args.empty() ? 0 : 1));
  try {
    app.parse(rev);
  } catch (const CLI::CallForHelp& e) {
    out << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    out << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::ParseError& e) {
    if (e.get_name() == "CallForHelp" || e.get_exit_code() == 0) {
      // Subcommand --help
      for (auto* sub : app.get_subcommands()) {
        out << sub->help();
        return 0;
      }
      out << app.help();
      return 0;
    }
    err << "cagemark: " << e.what() << "\n";
    err << "Run `cagemark --help` or `cagemark COMMAND --help`.\n";
    return static_cast<int>(ExitCode::Usage);
  }

  try {
    const ScopedLimits scoped_limits(lim);
    evidence.prepare(err);
    if (auto rc = evidence.run(out, err)) return *rc;
    if (*embed) {
      eo.watermark.rate_inverse = parse_rate(e_rate);
      if (!e_generators.empty()) eo.watermark.generators = parse_generators(e_generators);
      eo.watermark.modulation = parse_modulation(e_modulation);
      eo.watermark.code = parse_code(e_code);
      if (e_paper) eo.watermark.set_paper();
      if (e_no_spread) eo.watermark.spread = false;
      if (e_no_scramble) eo.watermark.scramble = false;
      if (!e_scheme.empty()) eo.scheme = parse_scheme(e_scheme);
      eo.spectral.solver = parse_solver(e_solver);
      eo.distortion = !e_no_distortion;
      eo.self_check = !e_no_self_check;
      if (embed_is_bulk(eo.input, eb)) {
        eo.key = load_key(e_key, err);
        return cmd_embed_bulk(eb, eo, e_message, e_json, out, err);
      }
      if (e_message.empty()) throw UsageError("embed needs --message M (for a folder also --messages CSV or --recipient ID)");
      eo.message = parse_message(e_message, eo.watermark.bits);
      eo.key = load_key(e_key, err);
      return cmd_embed(eo, e_json, out, err);
    }
    if (*verify) {
      vo.align = parse_align(v_align);
      vo.spectral.solver = parse_solver(v_solver);
      vo.key = load_key(v_key, err);
      if (verify_is_bulk(vb)) return cmd_verify_bulk(vb, vo, v_json, out, err);
      if (vo.record.empty()) throw UsageError("verify needs --record PATH (or --registry REG)");
      vo.suspect = vb.paths.at(0);
      return cmd_verify(vo, v_json, out, err);
    }
    if (*attack) {
      // Chain in command-line order.
      for (CLI::Option* opt : attack->parse_order()) {
        if (opt == o_noise) aa.steps.push_back({AttackStep::Noise, 0});
        else if (opt == o_noise_sym) aa.steps.push_back({AttackStep::NoiseSym, 0});
        else if (opt == o_scale) aa.steps.push_back({AttackStep::Scale, 0});
        else if (opt == o_quant) aa.steps.push_back({AttackStep::Quantize, 0});
        else if (opt == o_sim) aa.steps.push_back({AttackStep::Similarity, 0});
        else if (opt == o_reorder) aa.steps.push_back({AttackStep::Reorder, 0});
        else if (opt == o_draco) aa.steps.push_back({AttackStep::Draco, 0});
        else if (opt == o_subdivide) aa.steps.push_back({AttackStep::Subdivide, 0});
        else if (opt == o_triangulate) aa.steps.push_back({AttackStep::Triangulate, 0});
        else if (opt == o_simplify) aa.steps.push_back({AttackStep::Simplify, 0});
        else if (opt == o_simplify_to) aa.steps.push_back({AttackStep::SimplifyTo, 0});
        else if (opt == o_smooth) aa.steps.push_back({AttackStep::Smooth, 0});
        else if (opt == o_remesh) aa.steps.push_back({AttackStep::Remesh, 0});
        else continue;
      }
      // Values: each option may be given once; take its value.
      for (AttackStep& s : aa.steps) {
        CLI::Option* opt = s.kind == AttackStep::Noise      ? o_noise
                           : s.kind == AttackStep::NoiseSym ? o_noise_sym
                           : s.kind == AttackStep::Scale    ? o_scale
                           : s.kind == AttackStep::Quantize ? o_quant
                           : s.kind == AttackStep::Draco    ? o_draco
                           : s.kind == AttackStep::Subdivide ? o_subdivide
                           : s.kind == AttackStep::Simplify ? o_simplify
                           : s.kind == AttackStep::SimplifyTo ? o_simplify_to
                           : s.kind == AttackStep::Smooth   ? o_smooth
                                                            : nullptr;
        if (opt) s.value = opt->as<double>();
      }
      return cmd_attack(aa, out, err);
    }
    if (*inspect) return cmd_inspect(i_path, i_json, out, err);
    if (*distortion) return cmd_distortion(d_a, d_b, d_level, d_json, out, err);
    if (*convert) return cmd_convert(c_in, c_out, c_json, out, err);
    if (*subdivide) return cmd_subdivide(sa, out, err);
    if (*bench_draco) return cmd_bench_draco(bd, out, err);
    if (*r_list) return cmd_registry_list(r_path, r_json, out, err);
    if (*r_export) return cmd_registry_export(r_path, r_dir, out, err);
    if (*r_import) return cmd_registry_import(r_path, r_files, load_key(r_key, err), r_json, out, err, evidence.import_signer());
    if (*bench) {
      std::stringstream ss(b_attacks);
      std::string item;
      while (std::getline(ss, item, ','))
        if (!item.empty()) ba.attacks.push_back(item);
      return run_bench_command(ba, out, err);
    }
  } catch (const Error& e) {
    err << "cagemark: " << exit_code_name(e.code()) << " error: " << e.what() << "\n";
    return static_cast<int>(e.code());
  } catch (const std::bad_alloc&) {
    err << "cagemark: internal error: out of memory\n";
    return static_cast<int>(ExitCode::Internal);
  } catch (const std::exception& e) {
    err << "cagemark: internal error: " << e.what() << "\n";
    return static_cast<int>(ExitCode::Internal);
  }
  return static_cast<int>(ExitCode::Usage);
}

}  // namespace cagemark
