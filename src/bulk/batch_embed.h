#pragma once
/// \file batch_embed.h
/// `cagemark embed INDIR OUTDIR --registry REG`: a pipeline stage that mirrors an input tree,
/// marks every supported asset, and writes one record per asset into the registry.
///
/// Per asset, in this order:
/// 1. its SHA-256 is a recorded *output* of this key → already marked: skipped (copied through
///    unchanged) or, with `fail_on_marked`, refused;
/// 2. it is a recorded *input* with the same message and asset path, and the output is there
///    with the recorded hash → up to date: nothing to do (re-running a stage is idempotent);
/// 3. unless `check_marks` is off, it is identified against the registry like a suspect; a
///    detected mark (e.g. a marked asset converted or re-exported) → already marked, as 1;
/// 4. otherwise embed_file() marks it (staged self-check), and its record goes into the
///    registry; if that fails, the marked files are removed again — never an asset without
///    its record.
/// Other files are copied verbatim (textures, buffers) unless `copy_other` is off; the buffers
/// and textures only a failed asset refers to are withheld (never a .bin without its .gltf). A
/// failure is reported for its file and never stops the batch. The input tree is walked without
/// following links: a symbolic link leaving it is refused (exit 3 at the end), one inside it is
/// skipped unless `copy_links`, folder links and special files are skipped, and the key file (or
/// a link to it) is refused; each with its reason. No output replaces the key or an input
/// (core/file_io.h check_output_path), not even through a hard link.
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "bulk/inputs.h"
#include "core/error.h"
#include "pipeline/embed.h"

namespace cagemark {

struct BatchEmbedOptions {
  std::string input_root, output_root;
  std::string registry;                 ///< registry file (created when missing); may be empty
  bool sidecars = false;                ///< also keep `<output>.cagemark.json` next to each asset
  std::vector<std::string> files_from;  ///< when set: only these (relative to input_root)
  EmbedOptions embed;                   ///< template: key, watermark, spectral, write, ...
  std::string message;                  ///< --message for every asset (parse_message syntax)
  std::string recipient;                ///< --recipient: message derived per recipient
  std::map<std::string, MessageEntry> messages;  ///< --messages CSV by relative path
  bool fail_on_marked = false;
  bool check_marks = true;  ///< step 3 above
  bool copy_other = true;
  /// A symbolic link to a file inside the input folder is marked or copied as the file it
  /// points to (the output gets a regular file). Off: such links are skipped and reported.
  /// Links that leave the input folder are always refused, and the key file is never copied.
  bool copy_links = false;
  int jobs = 0;  ///< worker threads; 0 = all cores
};

/// What happened to one file.
struct BatchFile {
  std::string relative, output;
  std::string status;  ///< "marked", "up-to-date", "already-marked", "copied", "kept", "skipped",
                       ///< "withheld" (a buffer/texture of a failed asset), "failed", "refused"
  std::string detail;  ///< reason or error message
  ExitCode error = ExitCode::Ok;  ///< for failed/refused
  std::string message_hex, recipient;
  std::int64_t record_id = 0;
  double time_ms = 0;
  /// Files under the output folder that this asset's marking wrote (marked) or keeps (up to
  /// date), besides the record; the batch never copies an original over them.
  std::vector<std::string> owned;
  nlohmann::json to_json() const;
};

struct BatchEmbedResult {
  std::vector<BatchFile> files;               ///< in tree order
  std::map<std::string, std::size_t> counts;  ///< per status
  double elapsed_s = 0;
  bool failed() const;
  /// 0 when nothing failed, else the exit code of the first failed file.
  int exit_code() const;
  nlohmann::json to_json() const;  ///< {schema, schema_version, files[], summary{...}}
};

/// Progress callback: (files done, total). Called from worker threads, one at a time.
using BatchProgress = std::function<void(std::size_t, std::size_t)>;

/// Runs the batch. UsageError for unusable options (no input folder, no message source, ...);
/// per-file problems are results, not exceptions.
BatchEmbedResult run_batch_embed(const BatchEmbedOptions& options,
                                 const BatchProgress& progress = {});

}  // namespace cagemark
