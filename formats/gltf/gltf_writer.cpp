// Write-back of plain POSITION data and the layout of the edited buffers. Elements are written
// in place (same offsets, same component type), so a file whose cages did not move comes back
// with the same bytes; only new data (unpacked Draco, re-encoded streams, densified sparse
// accessors) changes a buffer's layout.
#include "formats/gltf/gltf_writer.h"

#include <algorithm>

#include "core/error.h"
#include "formats/gltf/weld.h"

namespace cagemark::gltf {

namespace {
constexpr int kArrayBuffer = 34962;
}

Writer::Writer(const Document& d)
    : d_(d), json_(d.json), buffers_(d.buffers), changed_(d.buffers.size(), false),
      model_bufs_(model_buffers(d.model)) {}

Json& Writer::primitive_json(const PrimitivePart& part) {
  return json_["meshes"][static_cast<std::size_t>(part.mesh)]["primitives"][static_cast<std::size_t>(part.primitive)];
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
      throw InputError("accessor " + std::to_string(a) + " holds the positions of two cages (glTF meshes "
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
    for (std::size_t i = c; i < raw.size(); i += nc) lo = std::min(lo, raw[i]), hi = std::max(hi, raw[i]);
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
    bool storage = true;
    for (std::size_t k = 0; k < slots.size(); ++k)
      if (e.changed[k] && (slots[k].buffer < 0 || static_cast<std::size_t>(slots[k].buffer) >= buffers_.size()))
        storage = false;
    if (storage) {
      for (std::size_t k = 0; k < slots.size(); ++k) {
        if (!e.changed[k]) continue;
        std::string& buf = buffers_[static_cast<std::size_t>(slots[k].buffer)];
        for (std::size_t c = 0; c < nc; ++c)
          store_component(&buf[slots[k].offset + c * static_cast<std::size_t>(cs)], acc.componentType,
                          e.raw[3 * k + c]);
        changed_[static_cast<std::size_t>(slots[k].buffer)] = true;
      }
    } else {
      // Elements that live nowhere (a sparse accessor without base data): write the accessor
      // out as plain data in a new view of the buffer that held its substitutions.
      int buffer = 0;
      if (acc.bufferView >= 0) buffer = d_.model.bufferViews[static_cast<std::size_t>(acc.bufferView)].buffer;
      else if (acc.sparse.isSparse) buffer = d_.model.bufferViews[static_cast<std::size_t>(acc.sparse.values.bufferView)].buffer;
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

std::string Writer::view_bytes(int view) const {
  const Json& v = d_.json["bufferViews"][static_cast<std::size_t>(view)];
  const std::size_t b = v.value("buffer", std::size_t(0)), off = v.value("byteOffset", std::size_t(0)),
                    len = v.value("byteLength", std::size_t(0));
  if (b >= d_.buffers.size() || off > d_.buffers[b].size() || len > d_.buffers[b].size() - off)
    throw InputError("buffer view " + std::to_string(view) + " reaches past the end of its buffer");
  return d_.buffers[b].substr(off, len);
}

void Writer::place_views() {
  auto pad4 = [](std::string& s) {
    while (s.size() % 4) s.push_back('\0');
  };
  Json& views = json_["bufferViews"];
  // A document may have buffers and no bufferViews (const operator[] on a missing key is UB).
  const std::size_t source_views = d_.json.contains("bufferViews") ? d_.json["bufferViews"].size() : 0;
  for (std::size_t b = 0; b < buffers_.size(); ++b) {
    std::vector<int> mine;
    bool replaced_here = false;
    for (std::size_t v = 0; v < source_views; ++v)
      if (views[v].value("buffer", -1) == static_cast<int>(b)) {
        mine.push_back(static_cast<int>(v));
        replaced_here = replaced_here || replaced_.count(static_cast<int>(v));
      }
    if (replaced_here) {
      std::sort(mine.begin(), mine.end(), [&](int x, int y) {
        return views[x].value("byteOffset", 0LL) < views[y].value("byteOffset", 0LL);
      });
      bool overlap = false;
      for (std::size_t k = 1; k < mine.size(); ++k)
        overlap = overlap || views[mine[k - 1]].value("byteOffset", 0LL) + views[mine[k - 1]].value("byteLength", 0LL) >
                                 views[mine[k]].value("byteOffset", 0LL);
      if (overlap) {
        // Views that overlap cannot be repacked: the new streams go after the old data.
        for (int v : mine) {
          auto it = replaced_.find(v);
          if (it == replaced_.end()) continue;
          pad4(buffers_[b]);
          views[v]["byteOffset"] = buffers_[b].size();
          views[v]["byteLength"] = it->second.size();
          buffers_[b] += it->second;
        }
      } else {
        std::string packed;
        for (int v : mine) {
          pad4(packed);
          auto it = replaced_.find(v);
          const std::string bytes = it != replaced_.end() ? it->second : view_bytes(v);
          views[v]["byteOffset"] = packed.size();
          views[v]["byteLength"] = bytes.size();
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
      if (!(e.is_string() && e.get<std::string>() == "KHR_draco_mesh_compression")) kept.push_back(e);
    if (kept.empty()) json_.erase(key);
    else json_[key] = std::move(kept);
  }
}

std::vector<WrittenFile> Writer::finish(const std::string& output) {
  apply_edits();
  place_views();
  return write_container(d_, std::move(json_), std::move(buffers_), changed_, output);
}

}  // namespace cagemark::gltf
