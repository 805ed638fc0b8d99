#include "core/file_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>

#include "core/error.h"

namespace cagemark {

std::string read_file(const std::string& path, std::size_t max_bytes) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw InputError("cannot read '" + path + "': no such file");
  if (std::filesystem::is_directory(path, ec))
    throw InputError("cannot read '" + path + "': it is a directory");
  // A FIFO or device could block or never end: only regular files (links to them included).
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError("cannot read '" + path + "': not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path + "': " + std::strerror(errno));
  in.seekg(0, std::ios::end);
  std::streamoff size = in.tellg();
  if (size < 0) throw InputError("cannot read '" + path + "': cannot determine its size");
  if (static_cast<std::size_t>(size) > max_bytes)
    throw InputError("'" + path + "' is " + std::to_string(size) + " bytes, over the limit of " +
                     std::to_string(max_bytes) + " bytes (raise it with --max-file-bytes)");
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (size > 0 && !in.read(bytes.data(), size))
    throw InputError("cannot read '" + path + "': read failed");
  return bytes;
}

unsigned process_umask() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("Umask:", 0) == 0)
      return static_cast<unsigned>(std::stoul(line.substr(6), nullptr, 8));
  // No /proc: the classic read (umask sets and returns); serialised against other callers.
  static std::mutex m;
  std::lock_guard<std::mutex> lock(m);
  const mode_t old = ::umask(077);
  ::umask(old);
  return static_cast<unsigned>(old);
}

namespace {

/// The folder `path` will be written in; OutputError when it does not exist.
std::filesystem::path output_folder(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw OutputError("cannot write '" + path + "': folder '" + dir.string() + "' does not exist");
  return dir;
}

/// `bytes` in a new temporary file beside `path` (mkstemp: 0600, never readable by others while
/// written), given `mode`, synced and closed; its name. OutputError, nothing left, on failure.
std::string write_temporary(const std::string& path, const std::filesystem::path& dir,
                            const std::string& bytes, unsigned mode) {
  std::string tmpl =
      (dir / ("." + std::filesystem::path(path).filename().string() + ".tmp-XXXXXX")).string();
  int fd = ::mkstemp(tmpl.data());
  if (fd < 0) throw OutputError("cannot write '" + path + "': " + std::strerror(errno));
  auto fail = [&](const std::string& why) {
    ::close(fd);
    ::unlink(tmpl.c_str());
    throw OutputError("cannot write '" + path + "': " + why);
  };
  const char* p = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(std::strerror(errno));
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fchmod(fd, static_cast<mode_t>(mode)) != 0) fail(std::strerror(errno));
  if (::fsync(fd) != 0) fail(std::strerror(errno));
  if (::close(fd) != 0) {
    ::unlink(tmpl.c_str());
    throw OutputError("cannot write '" + path + "': " + std::strerror(errno));
  }
  return tmpl;
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& bytes, FileAccess access) {
  check_output_path(path);
  const std::filesystem::path dir = output_folder(path);
  const unsigned wanted = access == FileAccess::Private ? 0600u : 0666u;
  const std::string tmp = write_temporary(path, dir, bytes, wanted & ~process_umask() & 0777u);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    int e = errno;
    ::unlink(tmp.c_str());
    throw OutputError("cannot write '" + path + "': " + std::strerror(e));
  }
}

void write_file_new(const std::string& path, const std::string& bytes, unsigned mode) {
  namespace fs = std::filesystem;
  const fs::path dir = output_folder(path);
  std::error_code ec;
  if (fs::exists(fs::symlink_status(fs::path(path), ec)))
    throw OutputError("'" + path + "' exists; cagemark never overwrites it (move it away first)");
  const std::string tmp = write_temporary(path, dir, bytes, mode);
  // link() refuses an existing target: no window in which another file could be replaced.
  if (::link(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    if (e == EEXIST)
      throw OutputError("'" + path + "' exists; cagemark never overwrites it (move it away first)");
    throw OutputError("cannot write '" + path + "': " + std::strerror(e));
  }
  ::unlink(tmp.c_str());
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {
  }, sb{};
  if (::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0)
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  namespace fs = std::filesystem;
  std::error_code ec;
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

namespace {

struct Protection {
  std::mutex mutex;
  int scopes = 0;
  /// (device, inode) -> (role, path as given)
  std::map<std::pair<dev_t, ino_t>, std::pair<std::string, std::string>> files;
};
Protection& protection() {
  static Protection p;
  return p;
}

}  // namespace

FileProtection::FileProtection() {
  std::lock_guard<std::mutex> lock(protection().mutex);
  ++protection().scopes;
}

FileProtection::~FileProtection() {
  std::lock_guard<std::mutex> lock(protection().mutex);
  if (--protection().scopes == 0) protection().files.clear();
}

void protect_file(const std::string& path, const std::string& role) {
  struct stat st {};
  if (path.empty() || ::stat(path.c_str(), &st) != 0)
    return;  // stat follows links: the file itself
  std::lock_guard<std::mutex> lock(protection().mutex);
  if (protection().scopes == 0) return;
  auto [it, fresh] =
      protection().files.emplace(std::make_pair(st.st_dev, st.st_ino), std::make_pair(role, path));
  if (!fresh && role == kKeyFileRole)
    it->second = {role, path};  // the key stays the key when also an input
}

std::string protected_role(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return "";
  std::lock_guard<std::mutex> lock(protection().mutex);
  const auto it = protection().files.find({st.st_dev, st.st_ino});
  return it == protection().files.end() ? "" : it->second.first;
}

void check_output_path(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return;  // a new file cannot be anything protected
  std::lock_guard<std::mutex> lock(protection().mutex);
  const auto it = protection().files.find({st.st_dev, st.st_ino});
  if (it == protection().files.end()) return;
  const auto& [role, original] = it->second;
  const std::string how =
      path == original ? "" : " ('" + original + "', the same file through a link)";
  throw UsageError("output '" + path + "' is " + role + how +
                   "; cagemark never writes over its key or its inputs — choose another path");
}

}  // namespace cagemark
