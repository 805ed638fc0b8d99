// RFC 3161 through OpenSSL's TS API against a local test TSA (tests/local_tsa.h): requests,
// responses reduced to tokens, the chain check against the trusted certificates, and the HTTP
// transport (libcurl) to a responder on 127.0.0.1. No public TSA is ever contacted.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "evidence/identity.h"
#include "evidence/timestamp.h"
#include "local_tsa.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

class Tsa : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("cagemark_tsa_" +
           std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  fs::path dir;
};

Digest imprint(const std::string& s) { return sha256(s); }

}  // namespace

TEST_F(Tsa, TokenVerifiesAgainstItsChainAndCarriesTheChosenTime) {
  test::LocalTsa tsa(dir.string());
  tsa.set_time(1798000000);  // 2026-12-23T04:26:40Z
  const Digest d = imprint("a record digest");
  const TimestampRequest req = make_timestamp_request(d);
  EXPECT_FALSE(req.nonce_hex.empty());
  const TimestampToken t = token_from_response(tsa.respond(req.der), d, req.nonce_hex);
  EXPECT_EQ(t.time, "2026-12-23T04:26:40Z");
  EXPECT_EQ(t.policy, "1.3.6.1.4.1.99999.1");
  EXPECT_NE(t.tsa.find("test test TSA"), std::string::npos) << t.tsa;
  TimestampToken info;
  EXPECT_EQ(verify_token(t.der, d, {tsa.ca_pem}, &info), "");
  EXPECT_EQ(info.time, t.time);
  // The TSA's own certificate as the anchor (a partial chain) is enough too.
  EXPECT_EQ(verify_token(t.der, d, {tsa.tsa_pem}), "");
  // The stored token parses on its own.
  EXPECT_EQ(parse_token(t.der).time, t.time);
}

TEST_F(Tsa, OtherDigestsOtherTsasAndOtherNoncesAreRefused) {
  test::LocalTsa tsa(dir.string(), "good");
  test::LocalTsa rogue(dir.string(), "rogue");
  const Digest d = imprint("record"), other = imprint("another record");
  const TimestampRequest req = make_timestamp_request(d);
  const std::string resp = tsa.respond(req.der);
  try {
    token_from_response(resp, other);
    ADD_FAILURE() << "a response over another digest was accepted";
  } catch (const RecordError& e) {
    EXPECT_NE(std::string(e.what()).find("covers another digest"), std::string::npos) << e.what();
  }
  EXPECT_THROW(token_from_response(resp, d, "0123"), RecordError);  // another request's nonce
  const TimestampToken t = token_from_response(resp, d, req.nonce_hex);
  EXPECT_NE(verify_token(t.der, other, {tsa.ca_pem}).find("covers another digest"),
            std::string::npos);
  // Signed by a TSA the verifier does not trust.
  const std::string why =
      verify_token(token_from_response(rogue.respond(req.der), d).der, d, {tsa.ca_pem});
  EXPECT_NE(why.find("does not verify"), std::string::npos) << why;
  // No trust anchors at all: never valid.
  EXPECT_NE(verify_token(t.der, d, {}), "");
  // A flipped byte in the token breaks its signature (or its structure).
  std::string bad = t.der;
  bad[bad.size() - 10] = static_cast<char>(bad[bad.size() - 10] ^ 0x01);
  EXPECT_NE(verify_token(bad, d, {tsa.ca_pem}), "");
  EXPECT_THROW(parse_token("not a token"), RecordError);
}

TEST_F(Tsa, HttpTransportReachesALocalResponder) {
  test::LocalTsa tsa(dir.string());
  tsa.set_time(1790000000);
  const std::string url = tsa.start_http();
  const Digest d = imprint("over http");
  const TimestampToken t = fetch_timestamp(url, d);
  EXPECT_EQ(tsa.requests.load(), 1);
  EXPECT_EQ(verify_token(t.der, d, {tsa.ca_pem}), "");
  EXPECT_EQ(t.time, "2026-09-21T14:13:20Z");
}

TEST_F(Tsa, UnreachableTsaIsAnInputErrorNamingTheUrl) {
  // A port nobody listens on: bind one, close it, then connect.
  int port = 0;
  {
    test::LocalTsa tsa(dir.string());
    const std::string url = tsa.start_http();
    port = std::stoi(url.substr(url.rfind(':') + 1));
  }
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/tsa";
  try {
    fetch_timestamp(url, imprint("x"));
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(url), std::string::npos) << e.what();
  }
  EXPECT_THROW(fetch_timestamp("ftp://127.0.0.1/x", imprint("x")), InputError);  // only http(s)
}

TEST(Identity, SignaturesVerifyOnlyForTheirKeyAndMessage) {
  const IdentityKey a = IdentityKey::generate(), b = IdentityKey::generate();
  const Bytes sig = a.sign("message");
  EXPECT_EQ(sig.size(), 64u);
  const IdentityKey a_pub = IdentityKey::from_public_bytes(a.public_bytes());
  EXPECT_FALSE(a_pub.has_private());
  EXPECT_TRUE(a_pub.verify("message", sig));
  EXPECT_FALSE(a_pub.verify("messagE", sig));
  EXPECT_FALSE(IdentityKey::from_public_bytes(b.public_bytes()).verify("message", sig));
  EXPECT_EQ(a.fingerprint(), a_pub.fingerprint());
  EXPECT_EQ(a.fingerprint().size(), 64u);
  EXPECT_NE(a.fingerprint(), b.fingerprint());
  const std::string binary("any\0bytes\xff", 11);
  EXPECT_EQ(base64_decode(base64_encode(binary)), binary);
  EXPECT_EQ(base64_decode(base64_encode(std::string("ab"))), "ab");
  EXPECT_THROW(base64_decode("a$=="), InputError);
}
