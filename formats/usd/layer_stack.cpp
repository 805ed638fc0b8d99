// USD layer stacks (layer_stack.h): follow the layers a top layer names, confined to its folder,
// mark the layers that hold the meshes and write the whole stack to the output's folder.
#include "formats/usd/layer_stack.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "core/text.h"
#include "formats/usd/usd_layer.h"

namespace cagemark {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kMaxLayers = 256;  // a stack deeper or wider than this is not an asset

std::string canonical_path(const fs::path& p) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return ec ? std::string() : c.lexically_normal().string();
}

bool inside(const std::string& folder, const std::string& p) {
  if (folder.empty() || p.empty()) return false;
  const fs::path rel = fs::path(p).lexically_relative(folder);
  if (rel.empty() || rel.is_absolute() || rel == ".") return false;
  for (const auto& part : rel)
    if (part == "..") return false;
  return true;
}

/// Why an asset path is not followed ("" when it is a relative path inside the folder).
std::string asset_problem(const std::string& a) {
  std::size_t i = 0;
  while (i < a.size() && (std::isalnum(static_cast<unsigned char>(a[i])) || a[i] == '+' ||
                          a[i] == '-' || a[i] == '.'))
    ++i;
  if (i > 1 && i < a.size() && a[i] == ':')
    return "has the scheme '" + a.substr(0, i) + ":'; only relative paths are followed";
  if (a.find('\0') != std::string::npos) return "contains a NUL byte";
  if (a.find('\\') != std::string::npos) return "contains a backslash; use '/'";
  if (a[0] == '/')
    return "is an absolute path; only relative paths inside the top layer's folder are followed";
  if (a[0] == '~') return "starts with '~' (a home folder)";
  for (const auto& part : fs::path(a))
    if (part == "..") return "leaves the folder through '..'";
  return "";
}

bool is_layer_name(const std::string& a) {
  std::string ext = fs::path(a).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".usd" || ext == ".usda" || ext == ".usdc";
}

}  // namespace

class UsdStackAsset final : public Asset {
 public:
  struct Layer {
    std::string rel, abs;
    usd::UsdLayer layer;
    std::vector<std::size_t> marked;  ///< layer mesh indices that are asset meshes
  };

  UsdStackAsset(const std::string& path, usd::UsdLayer top) {
    source_path = path;
    format = top.is_crate ? AssetFormat::Usdc : AssetFormat::Usda;
    folder_ = canonical_path(fs::path(path).has_parent_path() ? fs::path(path).parent_path()
                                                              : fs::path("."));
    const std::string abs = canonical_path(path);
    seen_.insert(abs);
    layers_.push_back({fs::path(path).filename().string(), abs, std::move(top), {}});
    follow(0);
    collect_meshes();
    for (const Layer& L : layers_) {
      notes.push_back("layer " + L.rel + " (" + (L.layer.is_crate ? "usdc" : "usda") +
                      "): " + std::to_string(L.marked.size()) + " marked mesh" +
                      (L.marked.size() == 1 ? "" : "es"));
      for (std::string& n : L.layer.notes("  " + L.rel + ":")) notes.push_back(std::move(n));
    }
    for (const std::string& m : missing_) notes.push_back("missing layer: " + m);
    for (const std::string& m : skipped_) notes.push_back("not followed: " + m);
  }

  std::vector<WrittenFile> write(const std::string& output, const std::vector<Positions>& positions,
                                 const AssetWriteOptions&) const override {
    std::vector<std::vector<Positions>> per(layers_.size());
    for (std::size_t l = 0; l < layers_.size(); ++l) per[l].resize(layers_[l].marked.size());
    for (std::size_t k = 0; k < mesh_of_.size() && k < positions.size(); ++k)
      per[mesh_of_[k].first][mesh_of_[k].second] = positions[k];
    const fs::path dir =
        fs::path(output).has_parent_path() ? fs::path(output).parent_path() : fs::path(".");
    std::vector<WrittenFile> out;
    for (std::size_t l = 0; l < layers_.size(); ++l) {
      const Layer& L = layers_[l];
      const std::string target = l == 0 ? output : (dir / L.rel).string();
      std::error_code ec;
      if (fs::exists(target, ec) && fs::equivalent(target, L.abs, ec))
        throw UsageError("writing the layer stack as '" + output + "' would overwrite its layer '" +
                         L.abs + "'; write it to another folder");
      const bool moved = std::any_of(per[l].begin(), per[l].end(),
                                     [](const Positions& p) { return p.rows() > 0; });
      out.push_back({target, moved ? L.layer.rewrite(L.marked, per[l]) : L.layer.source()});
    }
    return out;
  }

  UsdStackReport report() const {
    UsdStackReport r;
    r.missing = missing_;
    r.refused = refused_;
    r.skipped = skipped_;
    for (const Layer& L : layers_)
      r.layers.push_back({L.rel, L.layer.is_crate ? "usdc" : "usda", L.marked.size()});
    return r;
  }

 private:
  void report_missing(const std::string& what) {
    if (std::find(missing_.begin(), missing_.end(), what) == missing_.end())
      missing_.push_back(what);
  }

  void follow(std::size_t index) {
    const std::string from = layers_[index].rel;
    const fs::path base = fs::path(layers_[index].abs).parent_path();
    const std::vector<std::string> arcs = layers_[index].layer.asset_arcs();
    for (const std::string& a : arcs) {
      if (a.empty()) continue;  // a reference inside the layer itself
      const std::string why = asset_problem(a);
      if (!why.empty()) {
        report_missing(from + ": @" + a + "@ " + why);
        continue;
      }
      if (!is_layer_name(a)) {
        const std::string what =
            from + ": @" + a + "@ (not a .usd/.usda/.usdc layer; not followed, not copied)";
        if (std::find(skipped_.begin(), skipped_.end(), what) == skipped_.end())
          skipped_.push_back(what);
        continue;
      }
      const std::string abs = canonical_path(base / a);
      if (!inside(folder_, abs)) {
        report_missing(from + ": @" + a +
                       "@ resolves outside the top layer's folder (links are followed)");
        continue;
      }
      if (seen_.count(abs)) continue;
      std::error_code ec;
      if (!fs::is_regular_file(abs, ec)) {
        report_missing(from + ": @" + a + "@ is missing (no file " +
                       fs::path(abs).lexically_relative(folder_).string() + ")");
        continue;
      }
      if (layers_.size() >= kMaxLayers)
        throw InputError(layers_[0].rel + ": the layer stack names more than " +
                         std::to_string(kMaxLayers) + " layers");
      seen_.insert(abs);
      const std::string rel = fs::path(abs).lexically_relative(folder_).string();
      const std::string bytes = read_file(abs, limits().max_file_bytes);
      if (!usd::looks_like_usd_layer(bytes.substr(0, 16)))
        throw InputError(rel + " (named by " + from +
                         "): not a USD layer (neither '#usda' nor 'PXR-USDC' at its start)");
      layers_.push_back({rel, abs, usd::parse_usd_layer(bytes, rel, &budget_), {}});
      follow(layers_.size() - 1);
    }
  }

  void collect_meshes() {
    for (std::size_t l = 0; l < layers_.size(); ++l) {
      const std::vector<usd::LayerMesh> ms = layers_[l].layer.meshes();
      for (std::size_t i = 0; i < ms.size(); ++i) {
        if (!ms[i].unmarkable.empty() || !ms[i].cage) {
          refused_.push_back(layers_[l].rel + ":" + ms[i].path + ": " + ms[i].unmarkable);
          composed_ = composed_ || ms[i].composed;
          continue;
        }
        AssetMesh a;
        a.cage = *ms[i].cage;
        a.label = layers_[l].rel + ":" + ms[i].path;
        a.where = {{"layer", layers_[l].rel}, {"prim_path", ms[i].path}};
        meshes.push_back(std::move(a));
        mesh_of_.emplace_back(l, layers_[l].marked.size());
        layers_[l].marked.push_back(i);
      }
    }
    check_mesh_limit(layers_[0].rel, meshes.size());
    if (!meshes.empty()) return;
    std::string why = layers_[0].rel + ": no Mesh prim of the layer stack (" +
                      std::to_string(layers_.size()) + " layer" + (layers_.size() == 1 ? "" : "s") +
                      ") can be marked";
    if (!refused_.empty()) why += ": " + list_some(refused_);
    if (!missing_.empty()) why += "; missing layers: " + list_some(missing_);
    if (composed_ || refused_.empty())
      why += "; flatten the stage first, e.g. `usdcat --flatten in.usd -o flat.usda`";
    throw InputError(why);
  }

  std::string folder_;
  std::set<std::string> seen_;
  std::vector<Layer> layers_;
  std::vector<std::pair<std::size_t, std::size_t>> mesh_of_;  ///< asset mesh → (layer, marked slot)
  std::vector<std::string> missing_, refused_, skipped_;
  bool composed_ = false;  ///< some mesh is unmarked for composition (flattening would help)
  DecodeBudget budget_;    ///< shared by every layer of the stack
};

std::unique_ptr<Asset> read_usd_layer_asset(const std::string& bytes, const std::string& path) {
  const std::string name = fs::path(path).filename().string();
  usd::UsdLayer top = usd::parse_usd_layer(bytes, name);
  std::vector<std::string> arcs = top.asset_arcs();
  arcs.erase(std::remove(arcs.begin(), arcs.end(), std::string()), arcs.end());
  if (!arcs.empty()) return std::make_unique<UsdStackAsset>(path, std::move(top));
  std::unique_ptr<Asset> a;
  if (top.is_crate)
    a = std::make_unique<CrateAsset>(std::move(top.crate));
  else
    a = std::make_unique<UsdaAsset>(std::move(top.usda));
  a->source_path = path;
  return a;
}

const UsdStackAsset* as_usd_stack(const Asset& a) { return dynamic_cast<const UsdStackAsset*>(&a); }

UsdStackReport usd_stack_report(const UsdStackAsset& s) { return s.report(); }

}  // namespace cagemark
