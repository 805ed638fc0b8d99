// `cagemark embed` and `cagemark verify`: flags -> EmbedOptions / VerifyOptions (and their bulk
// forms for folders and registries) -> one library call each (commands.h, bulk_commands.h).
#include <memory>
#include <sstream>

#include "bulk_commands.h"
#include "cli_app.h"
#include "commands.h"
#include "core/error.h"
#include "key.h"
#include "scene_cli.h"
#include "spectral/basis.h"

namespace cagemark::cli {

const char* const kKeyHelp =
    "File holding the secret key (>= 16 bytes; trailing newline ignored). Without it the key is "
    "read from the CAGEMARK_KEY environment variable. Keys are never accepted as plain "
    "command-line values, never logged and never written into records.";

namespace {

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
      throw UsageError("--generators takes octal polynomials separated by commas, e.g. 7,5; got '" +
                       s + "'");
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

std::string solver_help() {
  return "Eigensolver: auto (dense up to " + std::to_string(SpectralOptions{}.dense_max_vertices) +
         " vertices, else partial shift-invert), dense or sparse";
}

/// Every flag of `embed`, as parsed.
struct EmbedFlags {
  EmbedOptions o;
  BulkEmbedArgs bulk;
  std::string message, rate = "auto", generators, scheme, solver = "auto", key;
  std::string modulation = "lff", code = "conv", layout;
  bool json = false, paper = false, no_spread = false, no_scramble = false, no_distortion = false,
       no_self_check = false;
  std::string signing_key;  ///< --signing-key (docs/threat-model.md)
};

void add_embed_flags(CLI::App* e, EmbedFlags& f) {
  EmbedOptions& o = f.o;
  e->add_option("input", o.input,
                "Asset to mark: .obj (OpenSubdiv tags), .off, .ply, .gltf, .glb (plain, Draco, "
                "quantized), .drc, .usda, .usdc/.usd (crate), .usdz, a USD top layer (its stack is "
                "followed); every cage large enough gets a mark; a folder for a batch")
      ->required();
  e->add_option("output", o.output,
                "Marked asset to write (format from its extension; same format keeps every byte "
                "but the coordinates); a folder for a batch")
      ->required();
  e->add_option("--message,-m", f.message,
                "Message: text (its UTF-8 bytes) or hex as hex:0123abcd / 0x0123abcd; left-padded "
                "with zero bits to --bits (a folder: for every asset)");
  e->add_option("--bits,-k", o.watermark.bits, "Payload size k in bits, 1..64")
      ->default_val(32)
      ->check(CLI::Range(1, 64));
  e->add_option("--strength,-a", o.watermark.alpha,
                "Strength alpha, as a fraction of the bounding box's largest side (paper: 0.005)")
      ->default_val(kDefaultAlpha)
      ->check(CLI::Range(0.0, 1.0));
  e->add_option(
       "--threshold,-T", o.watermark.T,
       "LFF threshold T (Eq. 10): coefficients below T get a linearly rising strength; 0 = n/10")
      ->default_val(0);
  e->add_option("--modulation", f.modulation,
                "lff (paper Eq. 9-10) or simple (additive, Eq. 7, the Ohbuchi baseline)")
      ->default_val("lff")
      ->check(CLI::IsMember({"lff", "simple"}));
  e->add_option("--code", f.code,
                "conv (convolutional + soft Viterbi) or repetition (the baseline)")
      ->default_val("conv")
      ->check(CLI::IsMember({"conv", "repetition"}));
  e->add_option("--rate", f.rate,
                "Code rate 1/2 or 1/3; auto = 1/3 when the cage has room, else 1/2")
      ->default_val("auto");
  e->add_option("--generators", f.generators,
                "Octal generator polynomials, comma-separated (default 7,5 at rate 1/2, 5,7,7 at "
                "1/3; e.g. 171,133 with -K 7)");
  e->add_option("--constraint-length,-K", o.watermark.constraint_length,
                "Constraint length K (default 3, as the paper)")
      ->default_val(0);
  e->add_option("--record,-r", o.record,
                "Reference record path (default OUTPUT.cagemark.json); written 0600: it holds the "
                "unmarked cage");
  e->add_option("--scheme", f.scheme,
                "Override the subdivision scheme: catmull-clark, loop or bilinear (default: from "
                "the file; else loop for all-triangle cages, catmull-clark otherwise)");
  e->add_option("--solver", f.solver, solver_help())->default_val("auto");
  e->add_flag("--paper", f.paper,
              "Run the paper's scheme exactly: no spreading over spare coefficients, no message "
              "scrambling, Eq. 19's plain mean");
  e->add_flag("--no-spread", f.no_spread,
              "Do not repeat the code word over the cage's spare coefficients");
  e->add_option("--max-coefficients", o.watermark.max_coefficients,
                "Cap on coefficients per axis when spreading (0 = every coefficient of a dense "
                "basis; 2 code words up to 2000 vertices, 1 above)")
      ->default_val(0);
  e->add_flag("--no-scramble", f.no_scramble,
              "Do not XOR the message with a keyed mask before coding");
  e->add_option("--layout", f.layout,
                "Where the mark goes: auto (the default: a cage whose symmetry group has an axis "
                "of 3 or more turns, or more than 4 elements, gets a mark on its "
                "symmetry-invariant carriers plus a spectral one orthogonal to them, read as one, "
                "so averaging the cage over its group cannot remove the mark; any other cage the "
                "spectral layout), spectral (coefficients 1..m, the paper's), invariant (as auto "
                "for any group, failing when it leaves too few carriers)")
      ->check(CLI::IsMember({"auto", "spectral", "invariant"}));
  e->add_flag("--no-distortion", f.no_distortion, "Skip the limit-surface distortion measurement");
  e->add_option("--distortion-level", o.distortion_level,
                "Subdivision level for the distortion measure (-1 = 3 up to 3k vertices, else 1)")
      ->default_val(-1)
      ->check(CLI::Range(-1, 5));
  e->add_flag("--no-self-check", f.no_self_check,
              "Do not re-read and verify the output before writing it");
  e->add_option(
       "--draco-bits", o.write.draco_bits,
       "Draco input: re-encode positions with N quantisation bits (default: the input's own)")
      ->check(CLI::Range(1, 30));
  e->add_flag("--no-draco", o.write.no_draco,
              "Draco input: write the marked asset without Draco compression");
  e->add_option("--max-draco-bits", o.max_draco_bits,
                "Draco input: a mesh whose mark does not survive its POSITION bits gets one more "
                "bit at a time up to N (the smallest that passes the self-check); 0 = never raise")
      ->default_val(16)
      ->check(CLI::Range(0, 30));
  e->add_flag("--require-all", o.require_all,
              "Refuse the asset (exit 5, nothing written) when any mesh cannot carry the mark; by "
              "default such meshes are left unmarked and listed as skipped (exit 0)");
  e->add_option("--key-file", f.key, kKeyHelp);
  e->add_flag("--json", f.json,
              "Print a JSON report (record, output, distortion {l1,l2,linf}, cages, timings_ms)");
  auto* g = e->add_option_group("Evidence",
                                "Signature and trusted time of the record (docs/threat-model.md)");
  g->add_option("--signing-key", f.signing_key,
                "Ed25519 private key (PEM, from `cagemark keygen`) that signs the record and the "
                "registry rows; a signed record's mark also binds its message (its scrambler is "
                "keyed by it), so the record cannot be fitted to a suspect after the fact");
  g->add_option("--tsa-url", o.evidence.tsa_url,
                "RFC 3161 timestamp authority (http:// or https://) asked for a token over each "
                "record (and the registry head): a time nobody can back-date");
}

void add_bulk_embed_flags(CLI::App* e, BulkEmbedArgs& b) {
  auto* g = e->add_option_group("Batch", "Folders and registries (docs/bulk.md)");
  g->add_option("--registry", b.registry,
                "Registry (SQLite) to add the record(s) to; created when missing, 0600 (it holds "
                "the original cages)");
  g->add_option("--files-from", b.files_from,
                "Mark only the files listed (one per line, relative to INPUT; - = stdin)");
  g->add_option("--messages", b.messages_csv, "CSV of relative path,message[,recipient] per asset");
  g->add_option("--recipient", b.recipient,
                "Derive each asset's message from this recipient id (keyed PRF, docs/bulk.md)");
  g->add_flag(
      "--fail-on-marked", b.fail_on_marked,
      "Refuse (and fail on) assets that already carry a recorded mark instead of skipping them");
  g->add_flag("--sidecars", b.sidecars,
              "Folder batch: also keep OUTPUT.cagemark.json next to each marked asset");
  g->add_flag("--no-mark-check", b.no_mark_check,
              "Folder batch: detect already-marked inputs by hash only (skip verifying them "
              "against the registry)");
  g->add_flag("--no-copy", b.no_copy,
              "Folder batch: do not copy files that are not assets (textures, buffers) to OUTPUT");
  g->add_flag("--copy-links", b.copy_links,
              "Folder batch: a symbolic link to a file inside INPUT is marked or copied as the "
              "file it points to (default: skipped and reported; links leaving INPUT are always "
              "refused, the key file is never copied)");
  g->add_flag("--jsonl", b.jsonl, "Folder batch: one JSON line per file");
  g->add_option("--jobs,-j", b.jobs, "Folder batch: worker threads (0 = all cores)")
      ->default_val(0);
}

int run_embed(EmbedFlags& f, std::ostream& out, std::ostream& err) {
  EmbedOptions& o = f.o;
  o.watermark.rate_inverse = parse_rate(f.rate);
  if (!f.generators.empty()) o.watermark.generators = parse_generators(f.generators);
  o.watermark.modulation = parse_modulation(f.modulation);
  o.watermark.code = parse_code(f.code);
  if (f.paper) o.watermark.set_paper();
  if (!f.layout.empty()) o.watermark.layout = parse_layout_choice(f.layout);
  if (f.no_spread) o.watermark.spread = false;
  if (f.no_scramble) o.watermark.scramble = false;
  if (!f.scheme.empty()) o.scheme = parse_scheme(f.scheme);
  o.spectral.solver = parse_solver(f.solver);
  o.distortion = !f.no_distortion;
  o.self_check = !f.no_self_check;
  if (!f.signing_key.empty())
    o.evidence.signer = std::make_shared<IdentityKey>(IdentityKey::load_private(f.signing_key));
  if (embed_is_bulk(o.input, f.bulk)) {
    o.key = load_key(f.key, err);
    return cmd_embed_bulk(f.bulk, o, f.message, f.json, out, err);
  }
  if (f.message.empty())
    throw UsageError(
        "embed needs --message M (for a folder also --messages CSV or --recipient ID)");
  o.message = parse_message(f.message, o.watermark.bits);
  o.key = load_key(f.key, err);
  return cmd_embed(o, f.json, out, err);
}

/// Every flag of `verify`, as parsed.
struct VerifyFlags {
  VerifyOptions o;
  BulkVerifyArgs bulk;
  std::string align = "affine", key, solver = "auto";
  bool json = false;
};

void add_verify_flags(CLI::App* v, VerifyFlags& f) {
  VerifyOptions& o = f.o;
  BulkVerifyArgs& b = f.bulk;
  v->add_option("suspects", b.paths,
                "Suspect assets (any supported format; may be reordered, moved, noised, scaled, "
                "quantised, tessellated); folders are searched recursively");
  v->add_option("--record,-r", o.record, "Reference record written by embed");
  v->add_option(
       "--align", f.align,
       "Global fit onto the reference once vertices correspond: affine (removes non-uniform "
       "scaling; our extension), similarity (pose only), none (paper Sec. 4.3)")
      ->default_val("affine")
      ->check(CLI::IsMember({"affine", "similarity", "none"}));
  v->add_option("--max-false-alarm", o.threshold,
                "Detected when the false-alarm probability is below this")
      ->default_val(kDefaultThreshold);
  v->add_option("--solver", f.solver, "Eigensolver, as for embed")->default_val("auto");
  v->add_option("--key-file", f.key, kKeyHelp);
  v->add_flag("--json", f.json,
              "Print JSON: detected, message (hex), bits_total, bits_matched, correlation (Eq. 20, "
              "%), false_alarm_probability, cages[]");
  auto* g = v->add_option_group("Bulk", "Several suspects, folders and registries (docs/bulk.md)");
  g->add_option("--registry", b.registry,
                "Identify each suspect among the records of this registry (asset, recipient)");
  g->add_option("--files-from", b.files_from,
                "Also verify the paths listed in FILE (one per line; - = stdin)");
  g->add_flag("--jsonl", b.jsonl, "One JSON line per suspect (schema cagemark-verify-line v1)");
  g->add_option("--report", b.report,
                "Also write an HTML report with distance heat maps (side files in REPORT_files/)");
  g->add_option("--jobs,-j", b.jobs,
                "Worker threads (0 = all cores): suspects of a bulk run, or the recorded cages of "
                "one suspect")
      ->default_val(0);
  g->add_option("--shard", b.shard,
                "Verify only shard I of N (I/N, 0-based; by a hash of each suspect's path)");
  g->add_option("--max-candidates", b.max_candidates,
                "Registry: candidate assets tried per suspect mesh")
      ->default_val(8)
      ->check(CLI::Range(1, 100000));
  g->add_flag("--exhaustive", b.exhaustive,
              "Registry: try every record of the key, not only the signature index's candidates");
  add_scene_budget_options(*v, o.budget);
  auto* ev = v->add_option_group(
      "Evidence", "Identity and time of the record or registry (docs/threat-model.md)");
  ev->add_option("--public-key", o.public_key,
                 "The owner's public key (PEM): the record, or the registry's rows, must be signed "
                 "by it (exit 4 otherwise)");
  ev->add_option("--tsa-cert", o.tsa_certs,
                 "PEM file of a TSA certificate to trust (its CA, or the TSA's own); repeat for "
                 "several: the record's token is verified against them")
      ->allow_extra_args(false);
}

int run_verify(VerifyFlags& f, std::ostream& out, std::ostream& err) {
  VerifyOptions& o = f.o;
  o.align = parse_align(f.align);
  o.spectral.solver = parse_solver(f.solver);
  o.key = load_key(f.key, err);
  if (verify_is_bulk(f.bulk)) return cmd_verify_bulk(f.bulk, o, f.json, out, err);
  if (o.record.empty()) throw UsageError("verify needs --record PATH (or --registry REG)");
  if (f.bulk.paths.empty()) throw UsageError("verify needs a suspect file or folder");
  o.suspect = f.bulk.paths.at(0);
  o.jobs = f.bulk.jobs;
  return cmd_verify(o, f.json, out, err);
}

}  // namespace

void add_mark_commands(CLI::App& app, Commands& commands) {
  auto ef = std::make_shared<EmbedFlags>();
  CLI::App* embed = app.add_subcommand(
      "embed", "Hide a message in a cage and write the marked asset plus its reference record");
  add_embed_flags(embed, *ef);
  add_bulk_embed_flags(embed, ef->bulk);
  commands.push_back(
      {embed, [ef](std::ostream& out, std::ostream& err) { return run_embed(*ef, out, err); }});

  auto vf = std::make_shared<VerifyFlags>();
  CLI::App* verify =
      app.add_subcommand("verify",
                         "Check suspects against a reference record or a registry; exit 0 if a "
                         "mark is detected, 1 if not (3: some suspect unreadable)");
  add_verify_flags(verify, *vf);
  commands.push_back(
      {verify, [vf](std::ostream& out, std::ostream& err) { return run_verify(*vf, out, err); }});
}

}  // namespace cagemark::cli
