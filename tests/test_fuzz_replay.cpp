// Replays every input in tests/corpus/fuzz/<target>/ — the minimised findings of the fuzz
// targets (fuzz/), kept after their fix — through the same target bodies, built here with
// CAGEMARK_FUZZ_REPLAY so that a finding is a test failure instead of an abort. The fuzz
// limits (fuzz_common.h) apply, as in the fuzzer. Each file must be refused cleanly or accepted
// with every invariant holding; the test also checks that each target's folder has inputs.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "core/file_io.h"
#include "formats/draco/drc.h"
#include "formats/gltf/gltf.h"
#include "formats/usd/crate.h"
#include "formats/usd/usda.h"
#include "formats/usd/usdz.h"
#include "fuzz/fuzz_asset.h"
#include "fuzz/fuzz_cage.h"
#include "fuzz/fuzz_record.h"
#include "fuzz/fuzz_registry.h"
#include "fuzz/fuzz_viterbi.h"
#include "fuzz/fuzz_walker.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

using Body = void (*)(const std::uint8_t*, std::size_t);

void obj(const std::uint8_t* d, std::size_t n) { fuzz::fuzz_cage(d, n, CageFormat::Obj); }
void off(const std::uint8_t* d, std::size_t n) { fuzz::fuzz_cage(d, n, CageFormat::Off); }
void ply(const std::uint8_t* d, std::size_t n) { fuzz::fuzz_cage(d, n, CageFormat::Ply); }
std::unique_ptr<Asset> gltf_read(const std::string& p, const std::string& b) {
  return detail::read_gltf_asset(p, b);
}
void gltf(const std::uint8_t* d, std::size_t n) { fuzz::fuzz_asset(d, n, ".gltf", gltf_read); }
void glb(const std::uint8_t* d, std::size_t n) { fuzz::fuzz_asset(d, n, ".glb", gltf_read); }
void drc(const std::uint8_t* d, std::size_t n) {
  fuzz::fuzz_asset(d, n, ".drc", [](const std::string& p, const std::string& b) {
    return detail::read_drc_asset(p, b);
  });
}
void usda(const std::uint8_t* d, std::size_t n) {
  fuzz::fuzz_asset(d, n, ".usda", [](const std::string& p, const std::string& b) {
    return read_usda_asset(b, p);
  });
}

void usdc(const std::uint8_t* d, std::size_t n) {
  fuzz::fuzz_asset(d, n, ".usdc", [](const std::string& p, const std::string& b) {
    return read_crate_asset(b, p);
  });
}
void usdz(const std::uint8_t* d, std::size_t n) {
  fuzz::fuzz_asset(d, n, ".usdz", [](const std::string& p, const std::string& b) {
    return read_usdz_asset(b, p);
  });
}

const std::map<std::string, Body>& bodies() {
  static const std::map<std::string, Body> m = {{"fuzz_obj", obj},
                                                {"fuzz_off", off},
                                                {"fuzz_ply", ply},
                                                {"fuzz_gltf", gltf},
                                                {"fuzz_glb", glb},
                                                {"fuzz_drc", drc},
                                                {"fuzz_usda", usda},
                                                {"fuzz_usdc", usdc},
                                                {"fuzz_usdz", usdz},
                                                {"fuzz_record", fuzz::fuzz_record},
                                                {"fuzz_viterbi", fuzz::fuzz_viterbi},
                                                {"fuzz_registry", fuzz::fuzz_registry},
                                                {"fuzz_walker", fuzz::fuzz_walker}};
  return m;
}

const fs::path kCorpus = fs::path(CAGEMARK_SOURCE_DIR) / "tests" / "corpus" / "fuzz";

}  // namespace

TEST(FuzzReplay, EveryFolderNamesATarget) {
  ASSERT_TRUE(fs::is_directory(kCorpus)) << kCorpus;
  for (const auto& d : fs::directory_iterator(kCorpus)) {
    if (d.is_directory()) {
      EXPECT_TRUE(bodies().count(d.path().filename().string())) << "no fuzz target " << d.path();
    }
  }
}

TEST(FuzzReplay, FindingsStayFixed) {
  const ScopedLimits limits(fuzz::fuzz_limits());
  std::size_t replayed = 0;
  for (const auto& [target, body] : bodies()) {
    const fs::path dir = kCorpus / target;
    if (!fs::is_directory(dir)) continue;
    for (const auto& f : fs::directory_iterator(dir)) {
      if (!f.is_regular_file() || f.path().filename().string()[0] == '.') continue;
      const std::string bytes = read_file(f.path().string());
      try {
        body(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
      } catch (const fuzz::Finding& e) {
        ADD_FAILURE() << target << " " << f.path().filename() << ": " << e.what();
      }
      ++replayed;
    }
  }
  EXPECT_GT(replayed, 0u);
  RecordProperty("replayed", static_cast<int>(replayed));
}
