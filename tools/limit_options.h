#pragma once
/// \file limit_options.h
/// The hostile-input limits (core/limits.h) as command-line flags of the app (every command
/// hands them up to it, so they are listed once, in `cagemark --help`):
/// `--max-file-bytes N`, `--max-vertices N`, `--max-faces N`, `--max-face-indices N`,
/// `--max-buffer-bytes N`, `--max-json-depth N`, `--max-meshes N`. A template over the CLI11 app
/// type so that this header needs no CLI11 include.
#include <string>

#include "core/limits.h"

namespace cagemark {

/// Adds the limit flags, bound to the fields of `l` (whose current values are the defaults
/// shown in --help), to `app` in an option group "Limits". App is CLI::App.
template <class App>
void add_limit_options(App& app, Limits& l) {
  auto* g = app.add_option_group(
      "Limits",
      "Bounds on hostile input: exceeding one is an input error (exit 3) naming the flag");
  auto add = [&](const char* flag, std::size_t& field, const char* what) {
    g->add_option(flag, field, what)->default_val(std::to_string(field));
  };
  add("--max-file-bytes", l.max_file_bytes,
      "Largest input file (asset, sibling .bin, record), bytes");
  add("--max-vertices", l.max_vertices, "Most vertices of one cage or decoded mesh");
  add("--max-faces", l.max_faces, "Most faces of one cage or decoded mesh");
  add("--max-face-indices", l.max_face_indices,
      "Most face-vertex indices (sum of face sizes) of one cage");
  add("--max-buffer-bytes", l.max_buffer_bytes,
      "Largest decoded buffer (glTF buffer or accessor data, Draco output), bytes");
  add("--max-json-depth", l.max_json_depth, "Deepest JSON nesting (glTF, records)");
  add("--max-meshes", l.max_meshes, "Most meshes (cages) in one asset");
}

}  // namespace cagemark
