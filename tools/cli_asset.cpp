// `cagemark subdivide`, `inspect`, `distortion` and `convert`: asset tools, each one library call.
#include <memory>

#include "cli_app.h"
#include "commands.h"

namespace cagemark::cli {

namespace {

void add_subdivide(CLI::App& app, Commands& commands) {
  struct Flags {
    SubdivideOptions o;
    bool json = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* s = app.add_subcommand(
      "subdivide",
      "Refine every cage with its own scheme and tags (OpenSubdiv: Catmull-Clark, Loop, bilinear; "
      "creases, corners, holes) and write the dense mesh");
  s->add_option("input", f->o.input, "Asset to subdivide (any supported format)")->required();
  s->add_option("output", f->o.output, "Refined mesh to write (format from the extension; no tags)")
      ->required();
  s->add_option("--levels,-l", f->o.levels, "Uniform refinement steps")
      ->default_val(2)
      ->check(CLI::Range(1, 6));
  s->add_flag("--limit", f->o.limit, "Place every refined vertex on the limit surface");
  s->add_flag("--triangulate", f->o.triangulate,
              "Split the refined quads into triangles (shorter diagonal)");
  s->add_flag("--json", f->json, "Print JSON: output, levels, meshes[] {vertices, faces}");
  commands.push_back({s, [f](std::ostream& out, std::ostream& err) {
                        return cmd_subdivide(f->o, f->json, out, err);
                      }});
}

void add_inspect(CLI::App& app, Commands& commands) {
  struct Flags {
    std::string path;
    bool json = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* i = app.add_subcommand(
      "inspect", "Describe an asset's cages: counts, face types, scheme, tags, spectrum, capacity");
  i->add_option("input", f->path, "Asset (any supported format)")->required();
  i->add_flag("--json", f->json, "Print JSON");
  commands.push_back({i, [f](std::ostream& out, std::ostream& err) {
                        return cmd_inspect(f->path, f->json, out, err);
                      }});
}

void add_distortion(CLI::App& app, Commands& commands) {
  struct Flags {
    std::string a, b;
    int level = 3;
    bool json = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* d = app.add_subcommand("distortion",
                                   "Distance between two assets' surfaces, cage by cage (paper "
                                   "Table 2: L1, L2, Linf, fraction of bbox)");
  d->add_option("original", f->a, "Reference asset (any supported format)")->required();
  d->add_option("other", f->b,
                "Other asset (same topology: limit surfaces are compared; else its vertices to the "
                "original's surface)")
      ->required();
  d->add_option("--level", f->level, "Subdivision level of both surfaces")
      ->default_val(3)
      ->check(CLI::Range(0, 5));
  d->add_flag("--json", f->json, "Print JSON");
  commands.push_back({d, [f](std::ostream& out, std::ostream& err) {
                        return cmd_distortion(f->a, f->b, f->level, f->json, out, err);
                      }});
}

void add_convert(CLI::App& app, Commands& commands) {
  struct Flags {
    std::string in, out;
    bool json = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* c =
      app.add_subcommand("convert",
                         "Convert an asset between formats (.obj/.off/.ply/.gltf/.glb/.drc/.usda; "
                         "OBJ and USDA keep tags)");
  c->add_option("input", f->in, "Input asset")->required();
  c->add_option("output", f->out, "Output path (format from the extension)")->required();
  c->add_flag("--json", f->json, "Print JSON");
  commands.push_back({c, [f](std::ostream& out, std::ostream& err) {
                        return cmd_convert(f->in, f->out, f->json, out, err);
                      }});
}

}  // namespace

void add_asset_commands(CLI::App& app, Commands& commands) {
  add_subdivide(app, commands);
  add_inspect(app, commands);
  add_distortion(app, commands);
  add_convert(app, commands);
}

}  // namespace cagemark::cli
