#pragma once
/// \file mark.h
/// Embedding a mark into an asset and verifying a suspect against its record.
#include <cstddef>
#include <string>
#include <vector>

#include "cagemark/key.h"

namespace cagemark::api {

/// What `cagemark embed INPUT OUTPUT` takes. Defaults are the CLI's.
struct EmbedSettings {
  std::string input;        ///< asset to mark (.obj .off .ply .gltf .glb .drc .usda ...)
  std::string output;       ///< marked asset to write (format from its extension)
  std::string record;       ///< reference record path; empty = OUTPUT.cagemark.json
  std::string message;      ///< text (its UTF-8 bytes) or hex as "hex:0123abcd"
  int bits = 32;            ///< payload size k, 1..64
  double strength = 0.005;  ///< alpha, a fraction of the bounding box's largest side
  bool paper = false;       ///< the paper's scheme exactly (no spreading, no scrambling)
  bool self_check = true;   ///< re-read the written files and verify them before keeping them
  bool distortion = true;   ///< measure the limit-surface distortion
};

/// What embed did.
struct EmbedResult {
  std::string output;              ///< the marked asset
  std::string record;              ///< the reference record (keep it private)
  std::vector<std::string> files;  ///< every file written, output first
  std::size_t cages_marked = 0;    ///< meshes that carry the mark
  std::size_t cages_skipped = 0;   ///< meshes left unmarked (listed in json["skipped"])
  double distortion_l2 = 0;  ///< limit-surface L2 distortion of the first cage (bbox fraction)
  std::string json;          ///< the full report (`embed --json`)
};

/// Marks `settings.input` and writes the marked asset and its record atomically.
EmbedResult embed(const EmbedSettings& settings, const Key& key);

/// What `cagemark verify SUSPECT --record RECORD` takes.
struct VerifySettings {
  std::string suspect;            ///< suspect asset (any supported format)
  std::string record;             ///< reference record written by embed
  double max_false_alarm = 1e-6;  ///< detected when the false-alarm probability is below this
};

/// The verdict.
struct VerifyResult {
  bool detected = false;
  std::string message_hex;  ///< decoded message of the best cage (hex)
  std::size_t bits_total = 0;
  std::size_t bits_matched = 0;
  /// P[an unmarked cage matches this many bits], assuming the message and record were fixed
  /// before the suspect existed.
  double false_alarm_probability = 1;
  std::string correspondence;  ///< how suspect and cage were matched ("identity", ...)
  std::string json;            ///< the full report (`verify --json`)
};

/// Verifies a suspect against a record. Throws only when nothing can be checked (unreadable
/// suspect, refused record); a suspect without the mark gives detected == false.
VerifyResult verify(const VerifySettings& settings, const Key& key);

}  // namespace cagemark::api
