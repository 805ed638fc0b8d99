#include "bulk/inputs.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "core/error.h"

namespace cagemark {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

bool is_sidecar(const std::string& path) { return ends_with(lower(path), ".cagemark.json"); }

/// True when `p` (canonical) is strictly inside `folder` (canonical).
bool inside(const fs::path& folder, const fs::path& p) {
  const fs::path rel = p.lexically_relative(folder);
  if (rel.empty() || rel == ".") return false;
  for (const auto& part : rel)
    if (part == "..") return false;
  return true;
}

/// Where an entry itself is (its folder resolved, its own name kept: a link stays a link).
fs::path location(const fs::path& p) {
  std::error_code ec;
  return fs::weakly_canonical(fs::absolute(p, ec).parent_path(), ec) / p.filename();
}

/// What `p` is, without following it; `root` is canonical.
TreeFile::Kind classify(const fs::path& p, const fs::path& root, std::string& target) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(p, ec);
  // A missing listed file is a file that cannot be read (reported so when it is read).
  if (fs::is_regular_file(st) || st.type() == fs::file_type::not_found) return TreeFile::Kind::File;
  if (!fs::is_symlink(st)) return TreeFile::Kind::NotAFile;
  const fs::path to = fs::weakly_canonical(fs::absolute(p, ec), ec);
  if (ec) {  // a loop, or too many levels: where it leads cannot be known
    target = "(unresolvable: " + ec.message() + ")";
    return TreeFile::Kind::LinkOutside;
  }
  target = to.string();
  if (!inside(root, to)) return TreeFile::Kind::LinkOutside;
  const fs::file_status ts = fs::status(to, ec);
  if (fs::is_directory(ts)) return TreeFile::Kind::LinkFolder;
  // A link to a FIFO or device is never opened (reading one could block forever).
  if (fs::exists(ts) && !fs::is_regular_file(ts)) return TreeFile::Kind::NotAFile;
  return TreeFile::Kind::LinkInside;
}

/// Every entry under `root` that is not a folder (links not followed), sorted by the generic
/// ('/'-separated) relative path, so the order never depends on the file system's.
std::vector<fs::path> sorted_entries(const fs::path& root) {
  std::vector<fs::path> files;
  std::error_code ec;
  fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec), end;
  if (ec) throw InputError("cannot list folder '" + root.string() + "': " + ec.message());
  for (; it != end; it.increment(ec)) {
    if (ec) throw InputError("cannot list folder '" + root.string() + "': " + ec.message());
    const std::string name = it->path().filename().string();
    const fs::file_status st = it->symlink_status(ec);
    if (fs::is_directory(st)) {
      if (name.rfind(".cagemark-stage-", 0) == 0) it.disable_recursion_pending();
      continue;
    }
    files.push_back(it->path());
  }
  std::sort(files.begin(), files.end(), [&](const fs::path& a, const fs::path& b) {
    return a.lexically_relative(root).generic_string() <
           b.lexically_relative(root).generic_string();
  });
  return files;
}

}  // namespace

bool is_asset_path(const std::string& path) {
  if (is_sidecar(path)) return false;
  const std::string ext = lower(fs::path(path).extension().string());
  for (const char* e : {".obj", ".off", ".ply", ".gltf", ".glb", ".drc", ".usda"})
    if (ext == e) return true;
  return false;
}

std::vector<std::string> read_path_list(const std::string& list, std::istream& in) {
  std::string text;
  if (list == "-") {
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  } else {
    std::error_code ec;
    if (!fs::is_regular_file(list, ec))
      throw UsageError("--files-from: cannot read '" + list + "'");
    std::ifstream f(list, std::ios::binary);
    text.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty()) out.push_back(line);
    start = end + 1;
  }
  return out;
}

std::vector<std::string> expand_suspects(const std::vector<std::string>& paths) {
  std::vector<std::string> out;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      // Suspects are only read: links to files are followed (as a named path would be).
      for (const fs::path& f : sorted_entries(p))
        if (is_asset_path(f.string()) && fs::is_regular_file(f, ec))
          out.push_back((fs::path(p) / f.lexically_relative(p)).string());
    } else {
      out.push_back(p);
    }
  }
  return out;
}

Shard parse_shard(const std::string& s) {
  const std::size_t slash = s.find('/');
  Shard sh;
  try {
    if (slash == std::string::npos) throw 0;
    std::size_t used = 0;
    sh.index = std::stoul(s.substr(0, slash), &used);
    if (used != slash) throw 0;
    sh.count = std::stoul(s.substr(slash + 1), &used);
    if (used != s.size() - slash - 1) throw 0;
  } catch (...) {
    throw UsageError("--shard takes I/N (0 <= I < N), e.g. 0/4; got '" + s + "'");
  }
  if (sh.count == 0 || sh.index >= sh.count)
    throw UsageError("--shard " + s + ": the index must be in 0.." +
                     std::to_string(sh.count ? sh.count - 1 : 0) + " (0-based)");
  return sh;
}

std::size_t shard_of(const std::string& path, std::size_t count) {
  const Digest d = sha256(path);
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | d[static_cast<std::size_t>(i)];
  return static_cast<std::size_t>(v % count);
}

std::vector<std::string> select_shard(const std::vector<std::string>& paths, const Shard& shard) {
  if (shard.count <= 1) return paths;
  std::vector<std::string> out;
  for (const std::string& p : paths)
    if (shard_of(p, shard.count) == shard.index) out.push_back(p);
  return out;
}

std::vector<TreeFile> walk_tree(const std::string& root, const std::string& exclude) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw UsageError("input folder '" + root + "' does not exist");
  const fs::path base = fs::weakly_canonical(root, ec);
  const fs::path ex = exclude.empty() ? fs::path() : fs::weakly_canonical(exclude, ec);
  std::vector<TreeFile> out;
  for (const fs::path& f : sorted_entries(root)) {
    if (!ex.empty() && (inside(ex, location(f)) || location(f) == ex)) continue;  // the output tree
    TreeFile t;
    t.relative = f.lexically_relative(root).generic_string();
    if (is_sidecar(t.relative)) continue;
    t.asset = is_asset_path(t.relative);
    t.kind = classify(f, base, t.target);
    out.push_back(std::move(t));
  }
  return out;
}

std::vector<TreeFile> listed_files(const std::string& root, const std::vector<std::string>& list) {
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(root, ec);
  std::vector<TreeFile> out;
  for (const std::string& entry : list) {
    fs::path p = fs::path(entry).is_absolute() ? fs::path(entry) : fs::path(root) / entry;
    const fs::path where = location(p);
    if (!inside(base, where))
      throw UsageError("--files-from entry '" + entry + "' is not inside the input folder '" +
                       root + "'");
    TreeFile t;
    t.relative = where.lexically_relative(base).generic_string();
    t.asset = is_asset_path(t.relative);
    t.kind = classify(p, base, t.target);
    out.push_back(std::move(t));
  }
  return out;
}

Bits recipient_message(const Bytes& key, const std::string& recipient, std::size_t k) {
  if (recipient.empty()) throw UsageError("--recipient needs a non-empty id");
  if (k < 1 || k > 64) throw UsageError("payload size must be 1..64 bits");
  const Digest d = hmac_sha256(key, "cagemark/recipient/v1\n" + recipient);
  Bits b(k);
  for (std::size_t i = 0; i < k; ++i) b[i] = (d[i / 8] >> (7 - i % 8)) & 1;
  return b;
}

namespace {

std::vector<std::string> csv_fields(const std::string& line, std::size_t line_no) {
  std::vector<std::string> f(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"')
        f.back() += '"', ++i;
      else if (c == '"')
        quoted = false;
      else
        f.back() += c;
    } else if (c == '"' && f.back().empty()) {
      quoted = true;
    } else if (c == ',') {
      f.emplace_back();
    } else {
      f.back() += c;
    }
  }
  if (quoted)
    throw UsageError("--messages line " + std::to_string(line_no) + ": unterminated quote");
  return f;
}

}  // namespace

std::map<std::string, MessageEntry> parse_messages_csv(const std::string& text) {
  std::map<std::string, MessageEntry> out;
  std::size_t start = 0, line_no = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    start = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> f = csv_fields(line, line_no);
    if (line_no == 1 && lower(f[0]) == "path") continue;  // header
    if (f.size() < 2 || f.size() > 3 || f[0].empty() ||
        (f[1].empty() && (f.size() < 3 || f[2].empty())))
      throw UsageError("--messages line " + std::to_string(line_no) +
                       ": expected path,message[,recipient] with a message or a recipient");
    const std::string rel = fs::path(f[0]).lexically_normal().generic_string();
    if (out.count(rel))
      throw UsageError("--messages line " + std::to_string(line_no) + ": '" + rel +
                       "' listed twice");
    out[rel] = {f[1], f.size() == 3 ? f[2] : ""};
  }
  return out;
}

}  // namespace cagemark
