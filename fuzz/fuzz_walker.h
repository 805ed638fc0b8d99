#pragma once
/// \file fuzz_walker.h
/// Body of the folder-walker target (fuzz_walker.cpp; replayed by tests/test_fuzz_replay.cpp
/// and run on random trees by tests/test_walker.cpp).
// The input bytes are a program that builds a small input tree — files, folders, symbolic
// links inside it, out of it (relative and absolute), to the key file, to folders, dangling
// and looping, FIFOs, hard links to the key, a key file inside the tree, and outputs that are
// already hard links to inputs — and then a folder batch (`embed INDIR OUTDIR`, non-asset files
// only: copies) runs on it, with or without --copy-links. Invariants:
//  1. the batch answers with a report, never another exception (fuzz_common.h);
//  2. nothing under OUTDIR is a symbolic link, holds the key's bytes or a file from outside
//     INDIR (their contents are marked), and every entry reported "refused" or "skipped" has
//     no output;
//  3. the key file, the outside file and every input keep their bytes;
//  4. every copied file holds the bytes of its input (through the link with --copy-links).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "bulk/batch_embed.h"
#include "core/file_io.h"
#include "fuzz/fuzz_common.h"

namespace cagemark::fuzz {

namespace walker {

namespace fs = std::filesystem;

inline std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// Names from a small alphabet, so that operations collide and nest.
inline std::string name(std::uint8_t b) {
  static const char* dirs[] = {"", "", "d/", "d/e/", "f/"};
  static const char* files[] = {"a.txt", "b.txt", "c.bin", "d", "e", "f", "g.txt", "x.obj"};
  return std::string(dirs[b % 5]) + files[(b / 5) % 8];
}

struct Tree {
  fs::path root, in, out, outside, key;
  std::string key_bytes = "walker-fuzz-key-0123456789abcdef";
  std::string outside_bytes = "OUTSIDE-THE-INPUT-FOLDER";
};

/// True when every folder from `base` down to `p`'s own folder is a real folder or missing
/// (never a link) and nothing is at `p` yet: the program then creates only new entries and
/// never writes through a link it made (into the key, the outside file or OUTDIR).
inline bool plain(const fs::path& base, const fs::path& p) {
  std::error_code ec;
  fs::path at = base;
  for (const auto& part : p.parent_path().lexically_relative(base)) {
    at /= part;
    const fs::file_status st = fs::symlink_status(at, ec);
    if (st.type() == fs::file_type::not_found) break;
    if (!fs::is_directory(st)) return false;
  }
  return true;
}
inline bool fresh(const fs::path& base, const fs::path& p) {
  std::error_code ec;
  return plain(base, p) && fs::symlink_status(p, ec).type() == fs::file_type::not_found;
}

/// One operation of the input program (3 bytes: kind, a, b).
inline void apply(const Tree& t, std::uint8_t kind, std::uint8_t a, std::uint8_t b) {
  std::error_code ec;
  const fs::path p = t.in / name(a);
  if (kind % 11 != 10 && !fresh(t.in, p)) return;
  fs::create_directories(p.parent_path(), ec);
  switch (kind % 11) {
    case 0: {  // a regular file
      std::ofstream(p, std::ios::binary) << "input " << name(a) << " " << int(b);
      break;
    }
    case 1:
      fs::create_directories(t.in / name(a) / "sub", ec);
      break;
    case 2:
      fs::create_symlink(fs::relative(t.in / name(b), p.parent_path(), ec), p, ec);
      break;
    case 3:
      fs::create_symlink(fs::relative(t.outside / "secret.txt", p.parent_path(), ec), p, ec);
      break;
    case 4:
      fs::create_symlink(b % 2 ? t.outside / "secret.txt" : fs::path("/etc/passwd"), p, ec);
      break;
    case 5:
      fs::create_symlink(b % 2 ? t.key : fs::relative(t.key, p.parent_path(), ec), p, ec);
      break;
    case 6:
      fs::create_hard_link(t.key, p, ec);
      break;
    case 7:
      ::mkfifo(p.c_str(), 0600);
      break;
    case 8:
      fs::create_symlink(b % 2 ? fs::path("..") : t.outside, p, ec);
      break;  // folders
    case 9:
      fs::create_symlink(p.filename(), p, ec);
      break;    // a loop onto itself
    case 10: {  // an output that already is a hard link to an input
      const fs::path o = t.out / name(b);
      if (!fresh(t.out, o) || !plain(t.in, p)) break;
      fs::create_directories(o.parent_path(), ec);
      if (fs::is_regular_file(fs::symlink_status(p, ec))) fs::create_hard_link(p, o, ec);
      break;
    }
  }
}

/// Contents of every regular file under `dir` (relative path -> bytes), links not followed.
inline std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (fs::is_regular_file(it->symlink_status(ec)))
      m[it->path().lexically_relative(dir).string()] = slurp(it->path());
  return m;
}

}  // namespace walker

inline void fuzz_walker(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  using namespace walker;
  init();
  Tree t;
  t.root = fs::temp_directory_path() / ("cagemark-fuzz-walker-" + std::to_string(::getpid()));
  t.in = t.root / "in";
  t.out = t.root / "out";
  t.outside = t.root / "outside";
  t.key = t.root / "key";
  std::error_code ec;
  fs::remove_all(t.root, ec);
  for (const fs::path& d : {t.in, t.out, t.outside}) fs::create_directories(d, ec);
  std::ofstream(t.outside / "secret.txt", std::ios::binary) << t.outside_bytes;
  std::ofstream(t.key, std::ios::binary) << t.key_bytes;
  const bool copy_links = size > 0 && (data[0] & 1);
  const bool key_inside = size > 0 && (data[0] & 2);
  if (key_inside) {  // the key kept in the asset folder itself
    t.key = t.in / "f" / "key";
    fs::create_directories(t.key.parent_path(), ec);
    std::ofstream(t.key, std::ios::binary) << t.key_bytes;
  }
  for (std::size_t i = 1; i + 2 < size && i < 1 + 3 * 24; i += 3)
    apply(t, data[i], data[i + 1], data[i + 2]);
  const auto inputs_before = snapshot(t.in);
  std::set<std::pair<dev_t, ino_t>> outputs_before;  // the hard links operation 10 made
  for (fs::recursive_directory_iterator it(t.out, ec), end; !ec && it != end; it.increment(ec)) {
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) == 0) outputs_before.insert({st.st_dev, st.st_ino});
  }

  BatchEmbedResult result;
  {
    FileProtection protection;  // as the CLI: the key file is protected
    protect_file(t.key.string(), kKeyFileRole);
    BatchEmbedOptions o;
    o.input_root = t.in.string();
    o.output_root = t.out.string();
    o.sidecars = true;
    o.message = "x";
    o.embed.key = Bytes(t.key_bytes.begin(), t.key_bytes.end());
    o.check_marks = false;
    o.copy_links = copy_links;
    o.jobs = 1;
    guarded([&] { result = run_batch_embed(o); });
  }

  // 2. What OUTDIR holds.
  for (fs::recursive_directory_iterator it(t.out, ec), end; !ec && it != end; it.increment(ec)) {
    require(!fs::is_symlink(it->symlink_status(ec)), "no output is a symbolic link");
    if (!fs::is_regular_file(it->symlink_status(ec))) continue;
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) == 0 && outputs_before.count({st.st_dev, st.st_ino}))
      continue;  // made by the program, not the batch (its bytes are checked as the input's)
    const std::string bytes = slurp(it->path());
    require(bytes.find(t.key_bytes) == std::string::npos, "no output holds the key");
    require(bytes.find(t.outside_bytes) == std::string::npos,
            "no output holds a file from outside");
  }
  for (const BatchFile& f : result.files) {
    if (f.status == "refused" || f.status == "skipped") {
      // An output there can only be an earlier hard link (operation 10) or a folder other
      // entries made, never a new file.
      struct stat so {};
      const bool exists = ::lstat(f.output.c_str(), &so) == 0 && !S_ISDIR(so.st_mode);
      if (exists && !outputs_before.count({so.st_dev, so.st_ino}))
        finding("invariant", ("a refused or skipped entry has no output: " + f.relative + " (" +
                              f.status + ": " + f.detail + ")")
                                 .c_str());
    }
    if (f.status == "copied") {
      const fs::path in = t.in / f.relative;
      require(slurp(f.output) == slurp(in), "a copy holds its input's bytes");
      require(copy_links || !fs::is_symlink(fs::symlink_status(in, ec)),
              "links are copied only when asked");
    }
  }
  // 3. Nothing read was changed.
  require(slurp(t.key) == t.key_bytes, "the key file is intact");
  require(slurp(t.outside / "secret.txt") == t.outside_bytes, "the outside file is intact");
  require(snapshot(t.in) == inputs_before, "every input is intact");
  fs::remove_all(t.root, ec);
}

}  // namespace cagemark::fuzz
