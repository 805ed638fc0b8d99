// The bounded scan (bounded_json.h). Why not json::parse with a callback: nlohmann's callback
// parser, after every object or array that ends, walks all the members of the enclosing
// container to find a discarded one, so a document of n sibling objects costs n²/2 steps. The
// SAX handler below does constant work per event, plus one sort of an object's keys when they
// did not arrive in order.
#include "json/bounded_json.h"

#include <algorithm>
#include <charconv>
#include <numeric>

namespace cagemark {

namespace {

using json = nlohmann::json;

/// One member of an open object: its key and, in the canonical text, where `"key":value`
/// starts and ends (without the comma before it).
struct Member {
  std::string key;
  std::size_t begin = 0, end = 0;
  bool written = false;  ///< false for the skipped root member
};

struct Frame {
  bool object = false;
  std::size_t start = 0;        ///< offset of '{' / '[' in the canonical text
  std::size_t items = 0;        ///< elements (arrays) or written members (objects)
  bool sorted = true;           ///< keys arrived in strictly increasing order so far
  std::vector<Member> members;  ///< objects: in arrival order
};

class Handler {
 public:
  Handler(const JsonScanOptions& o, JsonScan& r) : o_(o), r_(r) {
    for (const auto& p : o_.capture) capture_len_ = std::max(capture_len_, p.size());
  }

  bool null() { return scalar("null", nullptr); }
  bool boolean(bool b) { return scalar(b ? "true" : "false", b); }
  bool number_integer(json::number_integer_t v) { return integer(v); }
  bool number_unsigned(json::number_unsigned_t v) { return integer(v); }
  bool number_float(json::number_float_t v, const std::string&) {
    // The parser refuses non-finite numbers (1e999) before this event.
    char buf[64];
    char* end = nlohmann::detail::to_chars(buf, buf + sizeof buf, v);
    return scalar(std::string_view(buf, static_cast<std::size_t>(end - buf)), v);
  }
  bool string(std::string& s) {
    if (!before_value()) return false;
    if (writing()) put_string(s);
    if (capturing()) capture(json(s));
    return after_value();
  }
  bool binary(json::binary_t&) { return true; }  // never produced by JSON text

  bool start_object(std::size_t) { return open(true, '{'); }
  bool start_array(std::size_t) { return open(false, '['); }
  bool end_array() { return close(']'); }
  bool end_object() {
    Frame& f = stack_.back();
    if (!f.sorted && !reorder(f)) return false;
    return close('}');
  }

  bool key(std::string& k) {
    Frame& f = stack_.back();
    if (!f.members.empty() && f.sorted) {
      const int c = k.compare(f.members.back().key);
      if (c == 0 && o_.refuse_duplicate_keys) return duplicate(k);
      if (c < 0) f.sorted = false;
    }
    Member m;
    m.key = k;
    const bool skip = stack_.size() == 1 && std::find(o_.canonical_skip_root_keys.begin(),
                                                      o_.canonical_skip_root_keys.end(),
                                                      k) != o_.canonical_skip_root_keys.end();
    if (skip) {
      skipping_ = true;
    } else if (writing()) {
      if (f.items++ > 0) put(',');
      m.begin = out().size();
      m.written = true;
      put_string(k);
      put(':');
    }
    f.members.push_back(std::move(m));
    return ok_;
  }

  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& e) {
    refuse(JsonRefusal::Kind::Syntax, e.what(), 0);
    return false;
  }

 private:
  bool writing() const { return o_.canonical && !skipping_; }
  std::string& out() { return r_.canonical; }
  void put(std::string_view s) {
    out().append(s.data(), s.size());
    if (out().size() > o_.max_canonical_bytes)
      refuse(JsonRefusal::Kind::Canonical, "", out().size());
  }
  void put(char c) {
    out().push_back(c);
    if (out().size() > o_.max_canonical_bytes)
      refuse(JsonRefusal::Kind::Canonical, "", out().size());
  }
  /// As nlohmann's serializer writes a (valid UTF-8) string without ensure_ascii.
  void put_string(const std::string& s) {
    std::string& o = out();
    o.push_back('"');
    for (const char ch : s) {
      const auto c = static_cast<unsigned char>(ch);
      switch (c) {
        case '"':
          o += "\\\"";
          break;
        case '\\':
          o += "\\\\";
          break;
        case '\b':
          o += "\\b";
          break;
        case '\f':
          o += "\\f";
          break;
        case '\n':
          o += "\\n";
          break;
        case '\r':
          o += "\\r";
          break;
        case '\t':
          o += "\\t";
          break;
        default:
          if (c < 0x20) {
            static const char hex[] = "0123456789abcdef";
            o += "\\u00";
            o.push_back(hex[c >> 4]);
            o.push_back(hex[c & 15]);
          } else {
            o.push_back(ch);
          }
      }
    }
    put('"');
  }

  template <typename T>
  bool integer(T v) {
    char buf[24];
    const auto res = std::to_chars(buf, buf + sizeof buf, v);
    return scalar(std::string_view(buf, static_cast<std::size_t>(res.ptr - buf)), v);
  }
  /// A scalar written as `text`; `value` becomes a JSON value only when it is captured.
  template <typename T>
  bool scalar(std::string_view text, const T& value) {
    if (!before_value()) return false;
    if (writing()) put(text);
    if (capturing()) capture(json(value));
    return after_value();
  }

  /// Counts the value and writes the comma before an array element.
  bool before_value() {
    if (++r_.values > o_.max_values) {
      refuse(JsonRefusal::Kind::Values, "", r_.values);
      return false;
    }
    if (!stack_.empty() && !stack_.back().object && stack_.back().items++ > 0 && writing())
      put(',');
    return ok_;
  }
  /// Ends an object member's region; ends the skipped root member.
  bool after_value() {
    if (stack_.empty()) return ok_;
    Frame& f = stack_.back();
    if (f.object && !f.members.empty()) f.members.back().end = out().size();
    if (stack_.size() == 1) skipping_ = false;
    return ok_;
  }

  bool open(bool object, char bracket) {
    if (!before_value()) return false;
    if (stack_.size() + 1 > o_.max_depth) {
      refuse(JsonRefusal::Kind::Depth, "", stack_.size() + 1);
      return false;
    }
    if (!object) ++arrays_open_;
    Frame f;
    f.object = object;
    f.start = out().size();
    if (writing()) put(bracket);
    stack_.push_back(std::move(f));
    r_.depth = std::max(r_.depth, stack_.size());
    if (stack_.size() == 1) r_.root_is_object = object;
    return ok_;
  }
  bool close(char bracket) {
    if (writing()) put(bracket);
    if (!stack_.back().object) --arrays_open_;
    stack_.pop_back();
    return after_value();
  }

  /// An object whose keys came out of order: duplicates by sorting, and its canonical region
  /// (between the braces) rewritten with the members in key order — the same length.
  bool reorder(Frame& f) {
    std::vector<std::size_t> order(f.members.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return f.members[a].key < f.members[b].key; });
    for (std::size_t i = 1; i < order.size(); ++i)
      if (o_.refuse_duplicate_keys && f.members[order[i]].key == f.members[order[i - 1]].key)
        return duplicate(f.members[order[i]].key);
    if (!writing()) return ok_;
    std::string region;
    region.reserve(out().size() - f.start);
    for (std::size_t i : order) {
      const Member& m = f.members[i];
      if (!m.written) continue;
      if (!region.empty()) region.push_back(',');
      region.append(out(), m.begin, m.end - m.begin);
    }
    std::copy(region.begin(), region.end(),
              out().begin() + static_cast<std::ptrdiff_t>(f.start + 1));
    return ok_;
  }

  bool duplicate(const std::string& k) {
    refuse(JsonRefusal::Kind::DuplicateKey, k, 0);
    return false;
  }

  bool capturing() const {
    return capture_len_ > 0 && arrays_open_ == 0 && !stack_.empty() &&
           stack_.size() <= capture_len_ && stack_.back().object;
  }
  void capture(const json& value) {
    for (const auto& path : o_.capture) {
      if (path.size() != stack_.size()) continue;
      bool same = true;
      for (std::size_t i = 0; i < path.size() && same; ++i)
        same = stack_[i].members.back().key == path[i];
      if (!same) continue;
      std::string name;
      for (const std::string& p : path) name += (name.empty() ? "" : "/") + p;
      r_.captured[name] = value;
    }
  }

  /// The JSON pointer of the value being read, or (`of_object`) of the innermost object.
  std::string pointer(bool of_object) const {
    std::string p;
    const std::size_t n = of_object && !stack_.empty() ? stack_.size() - 1 : stack_.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Frame& f = stack_[i];
      p += '/';
      if (!f.object) {
        p += std::to_string(f.items > 0 ? f.items - 1 : 0);
        continue;
      }
      if (f.members.empty()) continue;
      for (char c : f.members.back().key)
        p += c == '~' ? std::string("~0") : c == '/' ? std::string("~1") : std::string(1, c);
    }
    return p;
  }

  void refuse(JsonRefusal::Kind kind, const std::string& detail, std::size_t count) {
    if (!ok_) return;
    ok_ = false;
    JsonRefusal r;
    r.kind = kind;
    r.detail = detail;
    r.where = pointer(kind == JsonRefusal::Kind::DuplicateKey);
    r.count = count;
    r_.refusal = std::move(r);
  }

  const JsonScanOptions& o_;
  JsonScan& r_;
  std::vector<Frame> stack_;
  std::size_t arrays_open_ = 0;
  std::size_t capture_len_ = 0;
  bool skipping_ = false;
  bool ok_ = true;
};

}  // namespace

JsonScan scan_json(std::string_view text, const JsonScanOptions& options) {
  JsonScan r;
  if (options.canonical) {
    // Compact text is never longer than its source unless numbers grow: one allocation.
    r.canonical.reserve(
        std::min(options.canonical_prefix.size() + text.size(), options.max_canonical_bytes));
    r.canonical = options.canonical_prefix;
  }
  Handler h(options, r);
  const bool ok = json::sax_parse(text.begin(), text.end(), &h);
  if (!ok && !r.refusal) r.refusal = JsonRefusal{JsonRefusal::Kind::Syntax, "parse stopped", "", 0};
  if (r.refusal) r.canonical.clear();
  return r;
}

}  // namespace cagemark
