// A small writer of USD crate layers for tests: the layout formats/usd/crate_file.h describes,
// built from specs given by path, so tests can make what no shared file has (time-sampled
// points, shared arrays, other versions, hostile counts). Not a general USD writer: prims,
// attributes, tokens, int / float / point arrays, token vectors and time samples only.
#pragma once
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "formats/usd/crate_bytes.h"

namespace cagemark::test {

class CrateBuilder {
 public:
  enum : std::uint32_t { kAttribute = 1, kPrim = 6, kPseudoRoot = 7 };
  using Fields = std::vector<std::pair<std::string, std::uint64_t>>;

  CrateBuilder() : data_(88, '\0') {
    tok("");
  }  // token 0 stays unused (a property -0 is ambiguous)

  std::uint32_t tok(const std::string& s) {
    const auto it = index_.find(s);
    if (it != index_.end()) return it->second;
    tokens_.push_back(s);
    return index_[s] = static_cast<std::uint32_t>(tokens_.size() - 1);
  }

  static std::uint64_t rep(std::uint8_t type, bool array, bool inlined, bool compressed,
                           std::uint64_t payload) {
    return (array ? 1ull << 63 : 0) | (inlined ? 1ull << 62 : 0) | (compressed ? 1ull << 61 : 0) |
           (std::uint64_t(type) << 48) | (payload & ((1ull << 48) - 1));
  }
  std::uint64_t token(const std::string& s) { return rep(11, false, true, false, tok(s)); }
  static std::uint64_t specifier(std::uint32_t s) { return rep(42, false, true, false, s); }

  std::uint64_t points(const std::vector<float>& xyz) {
    const std::uint64_t at = align();
    put64(xyz.size() / 3);
    data_.append(reinterpret_cast<const char*>(xyz.data()), xyz.size() * 4);
    return rep(24, true, false, false, at);
  }
  std::uint64_t ints(const std::vector<std::int32_t>& v, bool compress) {
    const std::uint64_t at = align();
    put64(v.size());
    if (!compress || v.size() < 16) {
      data_.append(reinterpret_cast<const char*>(v.data()), v.size() * 4);
      return rep(3, true, false, compress, at);
    }
    const std::string z = usd::crate::encode_ints32(std::vector<std::uint32_t>(v.begin(), v.end()));
    put64(z.size());
    data_ += z;
    return rep(3, true, false, true, at);
  }
  std::uint64_t floats(const std::vector<float>& v) {
    const std::uint64_t at = align();
    put64(v.size());
    data_.append(reinterpret_cast<const char*>(v.data()), v.size() * 4);
    return rep(8, true, false, false, at);
  }
  std::uint64_t token_vector(const std::vector<std::string>& v) {
    const std::uint64_t at = align();
    put64(v.size());
    for (const std::string& s : v) put32(tok(s));
    return rep(41, false, false, false, at);
  }
  /// Time samples: (time, value rep) pairs, laid out as the format does (jump, times rep,
  /// jump, count, value reps).
  std::uint64_t time_samples(const std::vector<std::pair<double, std::uint64_t>>& samples) {
    const std::uint64_t times_at = align();
    put64(samples.size());
    for (const auto& s : samples) data_.append(reinterpret_cast<const char*>(&s.first), 8);
    const std::uint64_t at = align();
    put64(8);
    put64(rep(48, false, false, false, times_at));
    put64(8);
    put64(samples.size());
    for (const auto& s : samples) put64(s.second);
    return rep(46, false, false, false, at);
  }

  void spec(const std::string& path, std::uint32_t type, const Fields& fields) {
    specs_.push_back({path, static_cast<std::uint32_t>(fieldsets_.size()), type});
    for (const auto& [name, r] : fields) {
      fieldsets_.push_back(static_cast<std::uint32_t>(fields_.size()));
      fields_.push_back({tok(name), r});
    }
    fieldsets_.push_back(~0u);
  }

  /// The layer, version 0.<minor>.0.
  std::string finish(int minor = 8) {
    std::string out = data_;
    out.replace(0, 8, "PXR-USDC");
    out[9] = static_cast<char>(minor);
    std::vector<std::pair<std::string, std::pair<std::uint64_t, std::uint64_t>>> toc;
    const auto section = [&](const char* name, const std::string& body) {
      toc.push_back({name, {out.size(), body.size()}});
      out += body;
    };
    // Paths first: they add their element tokens.
    const std::string paths = paths_section();
    std::string t;
    std::string raw;
    for (const std::string& s : tokens_) raw += s + std::string(1, '\0');
    const std::string z = usd::crate::lz4_compress(raw);
    t = u64(tokens_.size()) + u64(raw.size()) + u64(z.size()) + z;
    section("TOKENS", t);
    section("STRINGS", u64(0));
    std::vector<std::uint32_t> names;
    std::string reps;
    for (const auto& f : fields_) {
      names.push_back(f.first);
      reps += u64(f.second);
    }
    const std::string zr = usd::crate::lz4_compress(reps);
    section("FIELDS", u64(fields_.size()) + ints32(names) + u64(zr.size()) + zr);
    section("FIELDSETS", u64(fieldsets_.size()) + ints32(fieldsets_));
    section("PATHS", paths);
    std::vector<std::uint32_t> sp, sf, st;
    for (const auto& s : specs_) {
      sp.push_back(path_index_.at(s.path));
      sf.push_back(s.fieldset);
      st.push_back(s.type);
    }
    section("SPECS", u64(specs_.size()) + ints32(sp) + ints32(sf) + ints32(st));
    const std::uint64_t toc_at = out.size();
    out += u64(toc.size());
    for (const auto& [name, range] : toc) {
      std::string n(16, '\0');
      n.replace(0, std::strlen(name.c_str()), name);
      out += n + u64(range.first) + u64(range.second);
    }
    std::memcpy(&out[16], &toc_at, 8);
    return out;
  }

 private:
  struct Spec {
    std::string path;
    std::uint32_t fieldset, type;
  };
  struct Node {
    std::string name;
    bool property = false;
    std::vector<std::size_t> kids;
  };

  static std::string u64(std::uint64_t v) {
    return std::string(reinterpret_cast<const char*>(&v), 8);
  }
  static std::string ints32(const std::vector<std::uint32_t>& v) {
    const std::string z = usd::crate::encode_ints32(v);
    return u64(z.size()) + z;
  }
  void put64(std::uint64_t v) { data_ += u64(v); }
  void put32(std::uint32_t v) { data_.append(reinterpret_cast<const char*>(&v), 4); }
  std::uint64_t align() {
    while (data_.size() % 8) data_ += '\0';
    return data_.size();
  }

  /// The path tree of every spec path (and its ancestors), coded as index / element / jump.
  std::string paths_section() {
    std::vector<Node> nodes(1);  // 0 = "/"
    std::map<std::string, std::size_t> at{{"/", 0}};
    std::vector<std::string> names{"/"};
    const auto node = [&](const std::string& p, auto& self) -> std::size_t {
      const auto it = at.find(p);
      if (it != at.end()) return it->second;
      const std::size_t dot = p.find('.', p.rfind('/'));
      const bool prop = dot != std::string::npos;
      const std::size_t cut = prop ? dot : p.rfind('/');
      const std::string parent = cut == 0 ? "/" : p.substr(0, cut);
      const std::size_t pi = self(parent, self);
      nodes.push_back({p.substr(cut + 1), prop, {}});
      names.push_back(p);
      nodes[pi].kids.push_back(nodes.size() - 1);
      return at[p] = nodes.size() - 1;
    };
    for (const auto& s : specs_) node(s.path, node);
    for (std::size_t i = 0; i < names.size(); ++i)
      path_index_[names[i]] = static_cast<std::uint32_t>(i);
    std::vector<std::uint32_t> index, element, jump;
    const auto emit = [&](std::size_t n, bool sibling, auto& self) -> void {
      const std::size_t me = index.size();
      index.push_back(static_cast<std::uint32_t>(n));
      const std::int32_t e = n == 0 ? 0 : static_cast<std::int32_t>(tok(nodes[n].name));
      element.push_back(static_cast<std::uint32_t>(nodes[n].property ? -e : e));
      jump.push_back(0);
      for (std::size_t k = 0; k < nodes[n].kids.size(); ++k)
        self(nodes[n].kids[k], k + 1 < nodes[n].kids.size(), self);
      const bool child = !nodes[n].kids.empty();
      const std::int32_t j = child && sibling ? static_cast<std::int32_t>(index.size() - me)
                             : child          ? -1
                             : sibling        ? 0
                                              : -2;
      jump[me] = static_cast<std::uint32_t>(j);
    };
    emit(0, false, emit);
    return u64(names.size()) + u64(index.size()) + ints32(index) + ints32(element) + ints32(jump);
  }

  std::string data_;
  std::vector<std::string> tokens_;
  std::map<std::string, std::uint32_t> index_;
  std::vector<std::pair<std::uint32_t, std::uint64_t>> fields_;
  std::vector<std::uint32_t> fieldsets_;
  std::vector<Spec> specs_;
  std::map<std::string, std::uint32_t> path_index_;
};

}  // namespace cagemark::test
