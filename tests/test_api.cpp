// The public API (include/cagemark/) through the shared library, as a consumer links it.
#include <cagemark/cagemark.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;
namespace cm = cagemark::api;

namespace {

class Api : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() / ("cagemark_api_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string p(const std::string& name) const { return (dir / name).string(); }
  static std::string vase() { return std::string(CAGEMARK_SOURCE_DIR) + "/samples/vase.obj"; }
  fs::path dir;
  const cm::Key key = cm::Key::from_text("api-test-key-0123456789");
};

TEST_F(Api, EmbedThenVerifyDetectsTheMessageAndNotTheOriginal) {
  const cm::AssetInfo info = cm::read_asset_info(vase());
  ASSERT_EQ(info.meshes.size(), 1u);
  EXPECT_EQ(info.format, "obj");
  EXPECT_EQ(info.meshes[0].vertices, 289u);

  cm::EmbedSettings e;
  e.input = vase();
  e.output = p("vase.marked.obj");
  e.message = "hex:c0ffee42";
  const cm::EmbedResult r = cm::embed(e, key);
  EXPECT_EQ(r.cages_marked, 1u);
  EXPECT_EQ(r.record, p("vase.marked.obj.cagemark.json"));
  EXPECT_GT(r.distortion_l2, 0.0);
  EXPECT_LT(r.distortion_l2, 0.01);

  const cm::VerifyResult v = cm::verify({r.output, r.record, 1e-6}, key);
  EXPECT_TRUE(v.detected);
  EXPECT_EQ(v.message_hex, "c0ffee42");
  EXPECT_EQ(v.bits_matched, 32u);
  EXPECT_LT(v.false_alarm_probability, 1e-9);
  const cm::VerifyResult o = cm::verify({vase(), r.record, 1e-6}, key);
  EXPECT_FALSE(o.detected);

  const cm::RecordInfo rec = cm::read_record(r.record, key);
  EXPECT_EQ(rec.key_id, cm::key_id(key));
  ASSERT_EQ(rec.cages.size(), 1u);
  EXPECT_EQ(rec.cages[0].message_hex, "c0ffee42");
  EXPECT_EQ(rec.cages[0].bits, 32u);
}

TEST_F(Api, FailuresAreErrorsWithTheCliExitCodes) {
  try {
    (void)cm::read_asset_info(p("missing.obj"));
    FAIL() << "a missing file was read";
  } catch (const cm::Error& err) {
    EXPECT_EQ(err.exit_code(), 3);
    EXPECT_EQ(err.kind(), "input");
  }
  EXPECT_THROW((void)cm::Key::from_text("short"), cm::Error);
  cm::EmbedSettings e;
  e.input = vase();
  e.output = p("m.obj");
  e.message = "x";
  const cm::EmbedResult r = cm::embed(e, key);
  try {
    (void)cm::read_record(r.record, cm::Key::from_text("another-key-0123456789"));
    FAIL() << "a record was read with another key";
  } catch (const cm::Error& err) {
    EXPECT_EQ(err.exit_code(), 4);
  }
  e.output = vase();  // never over the input
  try {
    (void)cm::embed(e, key);
    FAIL() << "embed wrote over its input";
  } catch (const cm::Error& err) {
    EXPECT_EQ(err.exit_code(), 2);
  }
}

TEST_F(Api, ConvertWritesTheOtherFormat) {
  const auto files = cm::convert_asset(vase(), p("vase.ply"));
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(cm::read_asset_info(p("vase.ply")).meshes.at(0).vertices, 289u);
}

}  // namespace
