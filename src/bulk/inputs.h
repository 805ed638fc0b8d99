#pragma once
/// \file inputs.h
/// Which files a bulk command works on: suspects from paths (directories recursed, no glob
/// expansion of our own — the shell's is enough), `--files-from` lists, the mirror of an input
/// tree for batch embed, the stable `--shard I/N` split, and the per-asset message table.
#include <cstddef>
#include <istream>
#include <map>
#include <string>
#include <vector>

#include "core/bits.h"
#include "core/prf.h"

namespace cagemark {

/// True when the path's extension names a format read_asset reads (.obj .off .ply .gltf .glb
/// .drc .usda, any case). Record sidecars (`*.cagemark.json`) are not assets.
bool is_asset_path(const std::string& path);

/// Lines of a `--files-from` list (`-` = `in`): one path per line, CR stripped, empty lines
/// skipped; nothing else is interpreted (names may hold spaces or '#').
std::vector<std::string> read_path_list(const std::string& list, std::istream& in);

/// Suspects named by `paths`: a directory contributes every asset file below it (recursively,
/// sorted by path, as `dir/relative/path`); any other path is taken as it is, even when it does
/// not exist or is not an asset (it is then reported as unreadable, never silently dropped).
std::vector<std::string> expand_suspects(const std::vector<std::string>& paths);

/// `--shard I/N`: "I/N" with 0 <= I < N. UsageError otherwise.
struct Shard {
  std::size_t index = 0, count = 1;
};
Shard parse_shard(const std::string& s);
/// Shard of a path: the first 8 bytes of SHA-256(path) as a big-endian integer, modulo N. Depends
/// only on the path string, so shards computed on different machines partition the same list.
std::size_t shard_of(const std::string& path, std::size_t count);
std::vector<std::string> select_shard(const std::vector<std::string>& paths, const Shard& shard);

/// One file of a batch embed: its path relative to the input root ('/'-separated), whether it
/// is an asset (to mark) or another file (copied verbatim so the output mirrors the input), and
/// what the walker found there — symbolic links are never followed by the walk itself.
struct TreeFile {
  enum class Kind {
    File,         ///< a regular file
    LinkInside,   ///< a symbolic link to a file inside the root (copied only when asked to)
    LinkOutside,  ///< a symbolic link leaving the root (or dangling outside it): refused
    LinkFolder,   ///< a symbolic link to a folder inside the root: folders are not followed
    NotAFile,     ///< a FIFO, socket or device: never read
  };
  std::string relative;
  bool asset = false;
  Kind kind = Kind::File;
  std::string target;  ///< links: where the link leads (resolved), for the report
};
/// Every entry under `root` that is not a folder, sorted; skips record sidecars, cagemark
/// staging folders and anything under `exclude` (the output root, when it lies inside the input
/// root). Links and special files are listed with their kind, never followed.
std::vector<TreeFile> walk_tree(const std::string& root, const std::string& exclude);
/// The files named by a `--files-from` list, relative to `root` (absolute entries must lie
/// inside it), classified as walk_tree does. UsageError for an entry whose own location is
/// outside the root (a link inside the root that leads out is listed as LinkOutside).
std::vector<TreeFile> listed_files(const std::string& root, const std::vector<std::string>& list);

/// The message a recipient id stands for: the first k bits (most significant first) of
/// HMAC-SHA256(key, "cagemark/recipient/v1\n" + id). Keyed, so nobody without the key can tell
/// which message belongs to whom; the same id always gives the same message under one key.
Bits recipient_message(const Bytes& key, const std::string& recipient, std::size_t k);

/// `--messages CSV`: relative path → message text (parse_message syntax) and/or recipient id.
/// Columns `path,message[,recipient]`; an optional header row starting with `path`; fields may
/// be double-quoted ("" inside quotes is a quote). UsageError naming the line on a bad row.
struct MessageEntry {
  std::string message, recipient;
};
std::map<std::string, MessageEntry> parse_messages_csv(const std::string& text);

}  // namespace cagemark
