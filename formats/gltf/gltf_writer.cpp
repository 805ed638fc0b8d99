// Write-back of plain POSITION data and the layout of the edited buffers. Elements are written
// in place (same offsets, same component type), so a file whose cages did not move comes back
// with the same bytes; only new data (unpacked Draco, re-encoded streams, densified sparse
// accessors) changes a buffer's layout.
#include "formats/gltf/gltf_writer.h"

#include <algorithm>
#include <set>

#include "core/error.h"
#include "formats/gltf/weld.h"

namespace cagemark::gltf {

Writer::Writer(const Document& d)
    : d_(d),
      json_(d.json),
      buffers_(d.buffers),
      changed_(d.buffers.size(), false),
      model_bufs_(model_buffers(d.model)) {
  meshopt_ = meshopt_views(d.json, "'" + d.path + "'");
  no_data_ = meshopt_fallback_without_data(d.json);
  no_data_.resize(buffers_.size(), false);
  meshopt_dirty_.assign(meshopt_.size(), 0);
  for (const MeshoptView& v : meshopt_)
    if (!decoded_.count(v.target_buffer))
      decoded_[v.target_buffer] =
          std::string(model_bufs_.at(static_cast<std::size_t>(v.target_buffer)));
}

std::string& Writer::storage(int buffer) {
  auto it = decoded_.find(buffer);
  return it != decoded_.end() ? it->second : buffers_[static_cast<std::size_t>(buffer)];
}

Json& Writer::primitive_json(const PrimitivePart& part) {
  return json_["meshes"][static_cast<std::size_t>(part.mesh)]["primitives"]
              [static_cast<std::size_t>(part.primitive)];
}

Writer::Edit& Writer::edit_of(int a) {
  auto it = edits_.find(a);
  if (it != edits_.end()) return it->second;
  Edit e;
  e.original = read_accessor(d_.model, a, model_bufs_, false);
  e.raw = e.original;
  const std::size_t n = d_.model.accessors[static_cast<std::size_t>(a)].count;
  e.changed.assign(n, 0);
  e.owner.assign(n, -1);
  return edits_.emplace(a, std::move(e)).first->second;
}

void Writer::move_vertices(const PrimitivePart& part, const Positions& p) {
  const int a = part.position_accessor;
  const tinygltf::Accessor& acc = d_.model.accessors[static_cast<std::size_t>(a)];
  Edit& e = edit_of(a);
  for (std::size_t k = 0; k < part.cage_vertex.size(); ++k) {
    const std::uint32_t cv = part.cage_vertex[k];
    if (cv == detail::kNoVertex) continue;
    const long long owner = (static_cast<long long>(part.cage) << 32) | cv;
    double raw[3];
    for (int c = 0; c < 3; ++c)
      raw[c] = quantize_component(p(cv, c), acc.componentType, acc.normalized);
    if (e.owner[k] >= 0 && e.owner[k] != owner &&
        !std::equal(raw, raw + 3, e.raw.begin() + static_cast<std::ptrdiff_t>(3 * k)))
      throw InputError(
          "accessor " + std::to_string(a) +
          " holds the positions of two cages (glTF meshes "
          "sharing vertex data); they cannot carry different marks — give each mesh its "
          "own POSITION accessor");
    e.owner[k] = owner;
    for (int c = 0; c < 3; ++c) {
      e.raw[3 * k + static_cast<std::size_t>(c)] = raw[c];
      if (raw[c] != e.original[3 * k + static_cast<std::size_t>(c)]) e.changed[k] = 1;
    }
  }
}

void Writer::set_min_max(int a, const std::vector<double>& raw) {
  const tinygltf::Accessor& acc = d_.model.accessors[static_cast<std::size_t>(a)];
  const std::size_t nc = static_cast<std::size_t>(components_of(acc.type));
  if (raw.empty()) return;
  Json mn = Json::array(), mx = Json::array();
  for (std::size_t c = 0; c < nc; ++c) {
    double lo = raw[c], hi = raw[c];
    for (std::size_t i = c; i < raw.size(); i += nc)
      lo = std::min(lo, raw[i]), hi = std::max(hi, raw[i]);
    if (acc.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
      mn.push_back(lo);
      mx.push_back(hi);
    } else {
      mn.push_back(static_cast<long long>(lo));
      mx.push_back(static_cast<long long>(hi));
    }
  }
  Json& aj = json_["accessors"][static_cast<std::size_t>(a)];
  aj["min"] = mn;
  aj["max"] = mx;
}

void Writer::apply_edits() {
  for (auto& [a, e] : edits_) {
    if (std::none_of(e.changed.begin(), e.changed.end(), [](char c) { return c != 0; })) continue;
    const tinygltf::Accessor& acc = d_.model.accessors[static_cast<std::size_t>(a)];
    const std::vector<Slot> slots = element_slots(d_.model, a, model_bufs_);
    const std::size_t nc = 3;
    const int cs = component_size(acc.componentType);
    bool in_place = true;
    for (std::size_t k = 0; k < slots.size(); ++k)
      if (e.changed[k] &&
          (slots[k].buffer < 0 || static_cast<std::size_t>(slots[k].buffer) >= buffers_.size()))
        in_place = false;
    if (in_place) {
      for (std::size_t k = 0; k < slots.size(); ++k) {
        if (!e.changed[k]) continue;
        const int b = slots[k].buffer;
        std::string& buf = storage(b);
        for (std::size_t c = 0; c < nc; ++c)
          store_component(&buf[slots[k].offset + c * static_cast<std::size_t>(cs)],
                          acc.componentType, e.raw[3 * k + c]);
        for (std::size_t m = 0; m < meshopt_.size(); ++m)
          if (meshopt_[m].target_buffer == b && slots[k].offset >= meshopt_[m].target_offset &&
              slots[k].offset < meshopt_[m].target_offset + meshopt_[m].count * meshopt_[m].stride)
            meshopt_dirty_[m] = 1;
        // A meshopt fallback buffer without bytes of its own stays without (never a file).
        if (!no_data_[static_cast<std::size_t>(b)]) changed_[static_cast<std::size_t>(b)] = true;
      }
    } else {
      // Elements that live nowhere (a sparse accessor without base data): write the accessor
      // out as plain data in a new view of the buffer that held its substitutions.
      int buffer = 0;
      if (acc.bufferView >= 0)
        buffer = d_.model.bufferViews[static_cast<std::size_t>(acc.bufferView)].buffer;
      else if (acc.sparse.isSparse)
        buffer =
            d_.model.bufferViews[static_cast<std::size_t>(acc.sparse.values.bufferView)].buffer;
      const int v = new_view(buffer, pack(e.raw, acc.componentType), kArrayBuffer);
      Json& aj = json_["accessors"][static_cast<std::size_t>(a)];
      aj["bufferView"] = v;
      aj.erase("byteOffset");
      aj.erase("sparse");
    }
    set_min_max(a, e.raw);
  }
}

int Writer::new_view(int buffer, std::string bytes, int target) {
  if (!json_.contains("bufferViews")) json_["bufferViews"] = Json::array();
  const int index = static_cast<int>(json_["bufferViews"].size());
  Json v = {{"buffer", buffer}, {"byteOffset", 0}, {"byteLength", bytes.size()}};
  if (target) v["target"] = target;
  json_["bufferViews"].push_back(std::move(v));
  new_views_.push_back({index, buffer, std::move(bytes)});
  return index;
}

void Writer::reencode_meshopt() {
  const std::string where = "'" + d_.path + "'";
  std::set<int> views;
  for (std::size_t m = 0; m < meshopt_.size(); ++m) {
    if (!meshopt_dirty_[m]) continue;
    const MeshoptView& v = meshopt_[m];
    std::string& target = decoded_.at(v.target_buffer);
    const std::string data = target.substr(v.target_offset, v.count * v.stride);
    const std::string& src = d_.buffers.at(static_cast<std::size_t>(v.source_buffer));
    if (v.source_offset > src.size() || v.source_length > src.size() - v.source_offset)
      throw InputError(where + ": buffer view " + std::to_string(v.view) +
                       "'s compressed data lie outside their buffer");
    const std::string stream =
        encode_meshopt_view(v, data, src.substr(v.source_offset, v.source_length), where);
    // What a reader will decode (the EXPONENTIAL filter rounds): the bounds must be of that.
    MeshoptView back = v;
    back.source_offset = 0;
    back.source_length = stream.size();
    decode_meshopt_view(back, stream, target, where);
    std::string& own = buffers_[static_cast<std::size_t>(v.target_buffer)];
    if (!no_data_[static_cast<std::size_t>(v.target_buffer)] &&
        own.size() >= v.target_offset + data.size()) {
      own.replace(v.target_offset, data.size(), target, v.target_offset,
                  data.size());  // keep the fallback in step
      changed_[static_cast<std::size_t>(v.target_buffer)] = true;
    }
    replaced_meshopt_[v.view] = stream;
    views.insert(v.view);
  }
  if (views.empty()) return;
  BufferBytes bufs = model_bufs_;
  for (const auto& [b, bytes] : decoded_) bufs[static_cast<std::size_t>(b)] = bytes;
  for (const auto& [a, e] : edits_)
    if (views.count(d_.model.accessors[static_cast<std::size_t>(a)].bufferView) &&
        std::any_of(e.changed.begin(), e.changed.end(), [](char c) { return c != 0; }))
      set_min_max(a, read_accessor(d_.model, a, bufs, false));
}

std::string Writer::view_bytes(int view) const { return range_bytes({view, false}); }

Json& Writer::range_json(const Range& r) {
  Json& v = json_["bufferViews"][static_cast<std::size_t>(r.view)];
  return r.meshopt ? v["extensions"][kMeshopt] : v;
}

std::string Writer::range_bytes(const Range& r) const {
  const Json& v0 = d_.json["bufferViews"][static_cast<std::size_t>(r.view)];
  const Json& v = r.meshopt ? v0["extensions"][kMeshopt] : v0;
  const std::size_t b = v.value("buffer", std::size_t(0)),
                    off = v.value("byteOffset", std::size_t(0)),
                    len = v.value("byteLength", std::size_t(0));
  // The bytes as edited so far (positions written in place), at the source's offsets.
  if (b >= buffers_.size() || off > buffers_[b].size() || len > buffers_[b].size() - off)
    throw InputError("buffer view " + std::to_string(r.view) +
                     " reaches past the end of its buffer");
  return buffers_[b].substr(off, len);
}

void Writer::place_views() {
  auto pad4 = [](std::string& s) {
    while (s.size() % 4) s.push_back('\0');
  };
  Json& views = json_["bufferViews"];
  // A document may have buffers and no bufferViews (const operator[] on a missing key is UB).
  const std::size_t source_views =
      d_.json.contains("bufferViews") ? d_.json["bufferViews"].size() : 0;
  // Every byte range of the source: a view's own, and the compressed range of a meshopt view.
  std::vector<Range> ranges;
  for (std::size_t v = 0; v < source_views; ++v) {
    ranges.push_back({static_cast<int>(v), false});
    const Json& vj = d_.json["bufferViews"][v];
    if (vj.contains("extensions") && vj["extensions"].is_object() &&
        vj["extensions"].contains(kMeshopt))
      ranges.push_back({static_cast<int>(v), true});
  }
  auto replacement = [&](const Range& r) -> const std::string* {
    const auto& map = r.meshopt ? replaced_meshopt_ : replaced_;
    auto it = map.find(r.view);
    return it == map.end() ? nullptr : &it->second;
  };
  auto offset = [&](const Range& r) { return range_json(r).value("byteOffset", 0LL); };
  for (std::size_t b = 0; b < buffers_.size(); ++b) {
    std::vector<Range> mine;
    bool replaced_here = false;
    for (const Range& r : ranges)
      if (range_json(r).value("buffer", -1) == static_cast<int>(b)) {
        mine.push_back(r);
        replaced_here = replaced_here || replacement(r);
      }
    if (replaced_here) {
      std::stable_sort(mine.begin(), mine.end(),
                       [&](const Range& x, const Range& y) { return offset(x) < offset(y); });
      bool overlap = false;
      for (std::size_t k = 1; k < mine.size(); ++k)
        overlap =
            overlap || offset(mine[k - 1]) + range_json(mine[k - 1]).value("byteLength", 0LL) >
                           offset(mine[k]);
      if (overlap) {
        // Views that overlap cannot be repacked: the new streams go after the old data.
        for (const Range& r : mine) {
          const std::string* bytes = replacement(r);
          if (!bytes) continue;
          pad4(buffers_[b]);
          range_json(r)["byteOffset"] = buffers_[b].size();
          range_json(r)["byteLength"] = bytes->size();
          buffers_[b] += *bytes;
        }
      } else {
        std::string packed;
        for (const Range& r : mine) {
          pad4(packed);
          const std::string* rep = replacement(r);
          const std::string bytes = rep ? *rep : range_bytes(r);
          range_json(r)["byteOffset"] = packed.size();
          range_json(r)["byteLength"] = bytes.size();
          packed += bytes;
        }
        buffers_[b] = std::move(packed);
      }
      changed_[b] = true;
    }
    for (NewView& nv : new_views_) {
      if (nv.buffer != static_cast<int>(b)) continue;
      pad4(buffers_[b]);
      views[static_cast<std::size_t>(nv.index)]["byteOffset"] = buffers_[b].size();
      buffers_[b] += nv.bytes;
      changed_[b] = true;
    }
    if (changed_[b]) json_["buffers"][b]["byteLength"] = buffers_[b].size();
  }
}

void Writer::drop_draco_extension() {
  for (const char* key : {"extensionsUsed", "extensionsRequired"}) {
    if (!json_.contains(key) || !json_[key].is_array()) continue;
    Json kept = Json::array();
    for (const Json& e : json_[key])
      if (!(e.is_string() && e.get<std::string>() == "KHR_draco_mesh_compression"))
        kept.push_back(e);
    if (kept.empty())
      json_.erase(key);
    else
      json_[key] = std::move(kept);
  }
}

std::vector<WrittenFile> Writer::finish(const std::string& output) {
  apply_edits();
  reencode_meshopt();
  place_views();
  return write_container(d_, std::move(json_), std::move(buffers_), changed_, output);
}

}  // namespace cagemark::gltf
