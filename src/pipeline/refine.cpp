#include "pipeline/refine.h"

#include <memory>

#include "attacks/tessellate.h"
#include "core/error.h"
#include "core/file_io.h"
#include "formats/asset.h"

namespace cagemark {

nlohmann::json SubdivideReport::to_json() const {
  return {{"output", options.output},
          {"levels", options.levels},
          {"limit", options.limit},
          {"triangulate", options.triangulate},
          {"meshes", meshes}};
}

SubdivideReport subdivide_file(const SubdivideOptions& o) {
  if (same_file(o.input, o.output))
    throw UsageError("output '" + o.output +
                     "' is the input file; cagemark never overwrites its input");
  const AssetFormat f = asset_format_from_path(o.output, "");
  const std::unique_ptr<Asset> asset = read_asset(o.input);
  SubdivideReport r;
  r.options = o;
  std::vector<Cage> cages;
  for (AssetMesh& m : asset->meshes) {
    resolve_default_scheme(m.cage);  // as embed did: an all-triangle cage with no scheme is Loop
    Cage c = subdivide_mesh(m.cage, o.levels, o.limit);
    if (o.triangulate) c = triangulate_mesh(c);
    r.meshes.push_back({{"name", c.name},
                        {"vertices", c.num_vertices()},
                        {"faces", c.topology.num_faces()},
                        {"scheme", scheme_name(m.cage.tags.scheme)}});
    cages.push_back(std::move(c));
  }
  for (const WrittenFile& w : serialize_asset(cages, f, o.output)) {
    write_file_atomic(w.path, w.bytes);
    r.files.push_back(w.path);
  }
  return r;
}

}  // namespace cagemark
