// Shared by the evidence tests: a temporary folder, the CLI in-process, fresh keys from
// `cagemark keygen`, a local TSA (tests/local_tsa.h) and small record edits.
#pragma once
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_run.h"
#include "core/file_io.h"
#include "local_tsa.h"

namespace cagemark::test {

class EvidenceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = std::filesystem::temp_directory_path() /
          ("cagemark_" +
           std::string(::testing::UnitTest::GetInstance()->current_test_suite()->name()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    blob = std::string(CAGEMARK_SOURCE_DIR) + "/samples/blob.obj";
    ASSERT_TRUE(std::filesystem::exists(blob));
    tsa = std::make_unique<LocalTsa>(dir.string());
    tsa_url = tsa->start_http();
  }
  void TearDown() override {
    tsa.reset();
    std::filesystem::remove_all(dir);
  }
  std::string p(const std::string& name) const { return (dir / name).string(); }

  /// `cagemark keygen` for a party; its files are p(name).key / .ed25519.pem / .ed25519.pub.pem.
  void keygen(const std::string& name) {
    const Result r = cli({"keygen", p(name)});
    ASSERT_EQ(r.code, 0) << r.err;
  }
  std::string key(const std::string& name) const { return p(name) + ".key"; }
  std::string sk(const std::string& name) const { return p(name) + ".ed25519.pem"; }
  std::string pk(const std::string& name) const { return p(name) + ".ed25519.pub.pem"; }

  /// Signed, timestamped embed (fast: no distortion measure); the TSA's clock is set to `when`.
  Result embed(const std::string& in, const std::string& out, const std::string& who,
               const std::string& message, std::time_t when, bool timestamp = true) {
    tsa->set_time(when);
    std::vector<std::string> args = {"embed",  in,
                                     out,      "--message",
                                     message,  "--key-file",
                                     key(who), "--signing-key",
                                     sk(who),  "--no-distortion"};
    if (timestamp) {
      args.push_back("--tsa-url");
      args.push_back(tsa_url);
    }
    return cli(args);
  }

  nlohmann::json json_of(const std::string& text) const { return nlohmann::json::parse(text); }

  std::filesystem::path dir;
  std::string blob, tsa_url;
  std::unique_ptr<LocalTsa> tsa;
};

// Times the tests give the TSA: the owner marks first, the others later.
constexpr std::time_t kJanuary = 1767225600;  // 2026-01-01T00:00:00Z
constexpr std::time_t kMarch = 1772323200;    // 2026-03-01T00:00:00Z
constexpr std::time_t kJune = 1780272000;     // 2026-06-01T00:00:00Z

}  // namespace cagemark::test
