// A USDZ package as an Asset (usdz.h): the USD layers among its members, marked in place.
#include <algorithm>
#include <cctype>
#include <filesystem>

#include "core/error.h"
#include "core/limits.h"
#include "formats/usd/usd_layer.h"
#include "formats/usd/usdz.h"

namespace cagemark {

namespace {

bool is_layer_member(const std::string& name) {
  std::string ext = std::filesystem::path(name).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".usd" || ext == ".usda" || ext == ".usdc";
}

class UsdzAsset final : public Asset {
 public:
  UsdzAsset(ZipArchive zip, const std::string& path) : zip_(std::move(zip)) {
    format = AssetFormat::Usdz;
    source_path = path;
    const std::string label = std::filesystem::path(path).filename().string();
    if (!is_layer_member(zip_.members[0].name))
      throw InputError(label + " (USDZ): the first member is '" + zip_.members[0].name +
                       "'; a USDZ package starts with its USD layer");
    std::vector<std::string> refused;
    DecodeBudget budget;  // shared by every layer member
    for (std::size_t i = 0; i < zip_.members.size(); ++i) {
      if (!is_layer_member(zip_.members[i].name)) continue;
      const std::string data = zip_.data(zip_.members[i]);
      Member mem{i, usd::parse_usd_layer(data, zip_.members[i].name, &budget), {}};
      const std::vector<usd::LayerMesh> ms = mem.layer.meshes();
      for (std::size_t k = 0; k < ms.size(); ++k) {
        if (!ms[k].unmarkable.empty() || !ms[k].cage) {
          refused.push_back(zip_.members[i].name + ":" + ms[k].path + ": " + ms[k].unmarkable);
          continue;
        }
        AssetMesh a;
        a.cage = *ms[k].cage;
        a.label = zip_.members[i].name + ":" + ms[k].path;
        a.where = {{"member", zip_.members[i].name}, {"prim_path", ms[k].path}};
        meshes.push_back(std::move(a));
        mesh_of_.emplace_back(members_.size(), mem.marked.size());
        mem.marked.push_back(k);
      }
      notes.push_back("member " + zip_.members[i].name + ": " + std::to_string(mem.marked.size()) +
                      " marked mesh" + (mem.marked.size() == 1 ? "" : "es"));
      for (std::string& n : mem.layer.notes("  " + zip_.members[i].name + ":"))
        notes.push_back(std::move(n));
      members_.push_back(std::move(mem));
    }
    check_mesh_limit(label, meshes.size());
    if (meshes.empty()) {
      std::string why = label + " (USDZ): no Mesh prim of the package's layers can be marked";
      for (std::size_t i = 0; i < refused.size() && i < 5; ++i)
        why += (i ? "; " : ": ") + refused[i];
      throw InputError(why);
    }
  }

  std::vector<WrittenFile> write(const std::string& output, const std::vector<Positions>& positions,
                                 const AssetWriteOptions&) const override {
    std::vector<std::string> contents;
    for (const ZipMember& m : zip_.members) contents.push_back(zip_.data(m));
    std::vector<std::vector<Positions>> per(members_.size());
    for (std::size_t i = 0; i < members_.size(); ++i) per[i].resize(members_[i].marked.size());
    for (std::size_t k = 0; k < mesh_of_.size() && k < positions.size(); ++k)
      per[mesh_of_[k].first][mesh_of_[k].second] = positions[k];
    for (std::size_t i = 0; i < members_.size(); ++i)
      if (std::any_of(per[i].begin(), per[i].end(),
                      [](const Positions& p) { return p.rows() > 0; }))
        contents[members_[i].index] = members_[i].layer.rewrite(members_[i].marked, per[i]);
    return {{output, write_zip(zip_, contents)}};
  }

 private:
  struct Member {
    std::size_t index;  ///< in zip_.members
    usd::UsdLayer layer;
    std::vector<std::size_t> marked;
  };
  ZipArchive zip_;
  std::vector<Member> members_;
  std::vector<std::pair<std::size_t, std::size_t>> mesh_of_;
};

}  // namespace

std::unique_ptr<Asset> read_usdz_asset(const std::string& bytes, const std::string& path) {
  return std::make_unique<UsdzAsset>(
      read_zip(bytes, std::filesystem::path(path).filename().string()), path);
}

}  // namespace cagemark
