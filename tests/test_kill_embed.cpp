// A killed embed never leaves a truncated output: `cagemark embed` runs as a child process and
// gets SIGKILL at deterministic pseudo-random moments over its whole run (weighted towards the
// end, where the files are written); afterwards the output and the record are each either
// absent (or the old file, when one was there) or byte-identical to a complete run's.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <filesystem>

#include "core/file_io.h"
#include "core/prf.h"

extern char** environ;

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

const std::string kCagemark = std::string(CAGEMARK_BINARY_DIR) + "/tools/cagemark";

struct Child {
  pid_t pid = -1;
};

Child spawn_embed(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  Child c;
  const int rc = posix_spawn(&c.pid, kCagemark.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) c.pid = -1;
  return c;
}

/// Waits for the child; returns its exit status, or -signal when it was killed.
int wait_child(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void sleep_seconds(double s) {
  timespec ts{static_cast<time_t>(s),
              static_cast<long>((s - static_cast<double>(static_cast<time_t>(s))) * 1e9)};
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

bool present(const fs::path& p) {
  std::error_code ec;
  return fs::exists(p, ec);
}

}  // namespace

TEST(KillEmbed, OutputIsAbsentOldOrCompleteNeverTruncated) {
  ASSERT_TRUE(present(kCagemark)) << "needs the cagemark executable at " << kCagemark;
  const fs::path dir =
      fs::temp_directory_path() / ("cagemark_kill_embed_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string key = (dir / "key").string();
  write_file_atomic(key, "kill-embed-test-key-0123456789\n");
  ::chmod(key.c_str(), 0600);
  const std::string input = std::string(CAGEMARK_SOURCE_DIR) + "/samples/vase.obj";
  const fs::path out = dir / "m.obj", record = dir / "m.obj.cagemark.json";
  const std::vector<std::string> args = {kCagemark,  "embed",      input, out.string(),     "-m",
                                         "hex:feed", "--key-file", key,   "--no-distortion"};

  // Complete runs: the reference bytes (embedding is deterministic) and the shortest duration
  // (the first run may be slower: cold caches).
  double full = 1e9;
  for (int r = 0; r < 3; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    Child ref = spawn_embed(args);
    ASSERT_GT(ref.pid, 0);
    ASSERT_EQ(wait_child(ref.pid), 0);
    full = std::min(full, seconds_since(t0));
  }
  const std::string want_out = read_file(out.string()), want_record = read_file(record.string());
  ASSERT_GT(want_out.size(), 1000u);

  DetRng rng(20070611);
  int killed = 0, complete = 0, absent = 0, old_kept = 0;
  const std::string old_bytes = "# an older file that must survive intact\n";
  for (int trial = 0; trial < 16; ++trial) {
    fs::remove(out);
    fs::remove(record);
    const bool with_old = trial % 2 == 1;  // half the runs replace an existing output
    if (with_old) write_file_atomic(out.string(), old_bytes);
    // Half the kill times anywhere in the run, half in its last third (the writes).
    const double at = trial < 8 ? rng.uniform(0.0, 1.0) * full : rng.uniform(0.65, 1.0) * full;
    Child c = spawn_embed(args);
    ASSERT_GT(c.pid, 0);
    sleep_seconds(at);
    ::kill(c.pid, SIGKILL);
    const int status = wait_child(c.pid);
    killed += status == -SIGKILL;
    // A run that ended before its kill was faster than the reference (the machine's load
    // changed): it ended within `at`, so later kill times are scaled to that.
    if (status != -SIGKILL) full = std::min(full, at);

    if (present(out)) {
      const std::string got = read_file(out.string());
      if (got == want_out) {
        ++complete;
      } else {
        EXPECT_TRUE(with_old && got == old_bytes)
            << "trial " << trial << " (kill at " << at << " s of " << full << " s): the output is "
            << got.size() << " bytes, neither the old file nor the complete " << want_out.size();
        old_kept += with_old && got == old_bytes;
      }
    } else {
      EXPECT_FALSE(with_old) << "trial " << trial << ": the old output vanished";
      ++absent;
    }
    if (present(record)) {
      EXPECT_EQ(read_file(record.string()), want_record)
          << "trial " << trial << ": truncated record";
    }
    // Visible files are only the key, the output and the record; temporaries are hidden dot
    // files in the same folder (a SIGKILL leaves no chance to remove them).
    for (const auto& f : fs::directory_iterator(dir)) {
      const std::string name = f.path().filename().string();
      EXPECT_TRUE(name == "key" || name == "m.obj" || name == "m.obj.cagemark.json" ||
                  name[0] == '.')
          << "unexpected file " << name;
    }
  }
  // The schedule must really have interrupted runs, including some before anything was written.
  EXPECT_GE(killed, 6);
  EXPECT_GE(absent + old_kept, 3);
  RecordProperty("kills", killed);
  RecordProperty("complete", complete);
  fs::remove_all(dir);
}
