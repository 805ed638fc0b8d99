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

void write_file_atomic(const std::string& path, const std::string& bytes, FileAccess access) {
  namespace fs = std::filesystem;
  check_output_path(path);
  fs::path target(path);
  fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw OutputError("cannot write '" + path + "': folder '" + dir.string() + "' does not exist");
  std::string tmpl = (dir / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
  int fd = ::mkstemp(tmpl.data());  // created 0600: never readable by others while written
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
  const unsigned wanted = access == FileAccess::Private ? 0600u : 0666u;
  if (::fchmod(fd, static_cast<mode_t>(wanted & ~process_umask() & 0777u)) != 0)
    fail(std::strerror(errno));
  if (::fsync(fd) != 0) fail(std::strerror(errno));
  if (::close(fd) != 0) {
    ::unlink(tmpl.c_str());
    throw OutputError("cannot write '" + path + "': " + std::strerror(errno));
  }
  if (::rename(tmpl.c_str(), path.c_str()) != 0) {
    int e = errno;
    ::unlink(tmpl.c_str());
    throw OutputError("cannot write '" + path + "': " + std::strerror(e));
  }
}

void write_file_new(const std::string& path, const std::string& bytes, unsigned mode) {
  namespace fs = std::filesystem;
  fs::path target(path);
  fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw OutputError("cannot write '" + path + "': folder '" + dir.string() + "' does not exist");
  if (fs::exists(fs::symlink_status(target, ec)))
    throw OutputError("'" + path + "' exists; cagemark never overwrites it (move it away first)");
  std::string tmpl = (dir / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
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
  // link() refuses an existing target: no window in which another file could be replaced.
  if (::link(tmpl.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmpl.c_str());
    if (e == EEXIST)
      throw OutputError("'" + path + "' exists; cagemark never overwrites it (move it away first)");
    throw OutputError("cannot write '" + path + "': " + std::strerror(e));
  }
  ::unlink(tmpl.c_str());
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
