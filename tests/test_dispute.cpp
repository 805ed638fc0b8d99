// `cagemark dispute`, replaying the threat model's attacks through the CLI with fresh keys and a
// local TSA: a claim made from the owner's published asset (attack 1), a record with a chosen
// pattern for a fabricated original (attack 2), a pirate who re-marked a copy of the marked asset,
// and the cases where the evidence does not decide.
#include "core/error.h"
#include "dispute/dispute.h"
#include "evidence_fixture.h"
#include "formats/cage_io.h"
#include "record/record.h"

using namespace cagemark;
using namespace cagemark::test;
namespace fs = std::filesystem;

namespace {

class Dispute : public EvidenceTest {
 protected:
  void SetUp() override {
    EvidenceTest::SetUp();
    keygen("owner");
    // The owner marks the original and timestamps the record before publishing.
    ASSERT_EQ(embed(blob, p("published.obj"), "owner", "ACME", kJanuary).code, 0);
  }
  std::string claim(const std::string& who, const std::string& record) const {
    return "id=" + who + ",record=" + record + ",key=" + key(who) + ",public-key=" + pk(who);
  }
  nlohmann::json dispute(const std::string& asset, const std::vector<std::string>& claims,
                         int expect_code) {
    std::vector<std::string> args = {"dispute", asset, "--tsa-cert", tsa->ca_pem, "--json"};
    for (const std::string& c : claims) {
      args.push_back("--claim");
      args.push_back(c);
    }
    const Result r = cli(args);
    EXPECT_EQ(r.code, expect_code) << r.out << r.err;
    return r.out.empty() ? nlohmann::json() : json_of(r.out);
  }
  static const nlohmann::json& claim_of(const nlohmann::json& report, const std::string& id) {
    for (const auto& c : report["claims"])
      if (c["id"] == id) return c;
    throw std::runtime_error("no claim " + id);
  }
  std::string owner_claim() const { return claim("owner", p("published.obj.cagemark.json")); }
};

std::string reasons(const nlohmann::json& report) { return report["verdict"]["reasons"].dump(); }

}  // namespace

// Attack 1: perturb the owner's published cage, call it "my original", embed it, read what the
// published asset decodes to under that record, and embed again with exactly that message.
TEST_F(Dispute, PostHocClaimOnThePublishedAssetLosesToTheOwner) {
  keygen("claimant");
  ASSERT_EQ(
      cli({"attack", p("published.obj"), p("mine.obj"), "--noise-sym", "0.001", "--seed", "7"})
          .code,
      0);
  ASSERT_EQ(embed(p("mine.obj"), p("x1.obj"), "claimant", "ANY", kMarch).code, 0);
  Result r = cli({"verify", p("published.obj"), "--record", p("x1.obj.cagemark.json"), "--key-file",
                  key("claimant"), "--json"});
  ASSERT_EQ(r.code, 1) << r.out;
  const std::string decoded = json_of(r.out)["message"];
  ASSERT_EQ(embed(p("mine.obj"), p("x2.obj"), "claimant", "hex:" + decoded, kMarch).code, 0);
  // The message is bound into the keyed tables: choosing it after the fact no longer matches.
  r = cli({"verify", p("published.obj"), "--record", p("x2.obj.cagemark.json"), "--key-file",
           key("claimant"), "--json"});
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_LT(json_of(r.out)["bits_matched"].get<int>(), 27) << r.out;

  const nlohmann::json d =
      dispute(p("published.obj"), {owner_claim(), claim("claimant", p("x2.obj.cagemark.json"))}, 0);
  EXPECT_EQ(d["verdict"]["first"], "owner") << d.dump(1);
  const auto& owner = claim_of(d, "owner");
  const auto& claimant = claim_of(d, "claimant");
  EXPECT_TRUE(owner["mark_in_asset"]["detected"].get<bool>());
  EXPECT_FALSE(claimant["mark_in_asset"]["detected"].get<bool>());
  // The claimant's "original" carries the owner's mark; the owner's original not the claimant's.
  EXPECT_TRUE(owner["mark_in_other_originals"]["claimant"]["detected"].get<bool>());
  EXPECT_FALSE(claimant["mark_in_other_originals"]["owner"]["detected"].get<bool>());
  EXPECT_EQ(owner["signed_time"], "2026-01-01T00:00:00Z");
  EXPECT_EQ(claimant["signed_time"], "2026-03-01T00:00:00Z");
  EXPECT_TRUE(owner["signature_ok"].get<bool>());
  EXPECT_TRUE(claimant["digest_ok"].get<bool>());
}

// Attack 1 with unsigned records: an unsigned mark does not bind its message, so the fitted
// record matches the published asset — and says it is no evidence; the dispute refuses the
// unsigned claim and names the owner.
TEST_F(Dispute, UnsignedPostHocClaimMatchesButIsNoEvidence) {
  keygen("claimant");
  ASSERT_EQ(
      cli({"attack", p("published.obj"), p("mine.obj"), "--noise-sym", "0.001", "--seed", "7"})
          .code,
      0);
  auto unsigned_embed = [&](const std::string& out, const std::string& message) {
    return cli({"embed", p("mine.obj"), p(out), "--message", message, "--key-file", key("claimant"),
                "--no-distortion"})
        .code;
  };
  ASSERT_EQ(unsigned_embed("u1.obj", "ANY"), 0);
  Result r = cli({"verify", p("published.obj"), "--record", p("u1.obj.cagemark.json"), "--key-file",
                  key("claimant"), "--json"});
  ASSERT_EQ(r.code, 1) << r.out;
  ASSERT_EQ(unsigned_embed("u2.obj", "hex:" + json_of(r.out)["message"].get<std::string>()), 0);
  r = cli({"verify", p("published.obj"), "--record", p("u2.obj.cagemark.json"), "--key-file",
           key("claimant"), "--json"});
  EXPECT_EQ(r.code, 0) << r.out;  // the fitted message matches: what binding prevents
  EXPECT_NE(r.out.find("unsigned record"), std::string::npos) << r.out;

  const nlohmann::json d =
      dispute(p("published.obj"), {owner_claim(), claim("claimant", p("u2.obj.cagemark.json"))}, 0);
  EXPECT_EQ(d["verdict"]["first"], "owner") << d.dump(1);
  const auto& claimant = claim_of(d, "claimant");
  EXPECT_FALSE(claimant["signature_ok"].get<bool>());
  EXPECT_TRUE(claimant["refused"].get<bool>()) << claimant.dump(1);
  EXPECT_NE(reasons(d).find("claimant is refused"), std::string::npos) << reasons(d);
}

// Attack 2: the forger's record claims a fabricated original F = published - W with the
// pattern W chosen for another salt. The claim is refused, and the owner named.
TEST_F(Dispute, ForgedRecordIsRefusedAndTheOwnerNamed) {
  keygen("forger");
  ASSERT_EQ(embed(p("published.obj"), p("f.obj"), "forger", "MINE", kMarch).code, 0);
  std::string t = read_file(key("forger"));
  t.pop_back();
  const Bytes fkey(t.begin(), t.end());
  Record rec = parse_record(read_file(p("f.obj.cagemark.json")), fkey);
  rec.cages[0].original.positions =
      2 * read_cage(p("published.obj")).cage.positions - read_cage(p("f.obj")).cage.positions;
  const std::string forged = serialize_record(rec, fkey, nullptr);
  write_file_atomic(p("forged.json"), forged);
  const nlohmann::json d =
      dispute(p("published.obj"), {owner_claim(), claim("forger", p("forged.json"))}, 0);
  EXPECT_EQ(d["verdict"]["first"], "owner") << d.dump(1);
  const auto& forger = claim_of(d, "forger");
  EXPECT_TRUE(forger["refused"].get<bool>());
  EXPECT_TRUE(forger["refusal"].get<std::string>().find("watermark.salt") != std::string::npos)
      << forger.dump(1);
  EXPECT_FALSE(forger["digest_ok"].get<bool>());
}

// A pirate takes a copy of the marked asset and marks it again with their own key: both marks
// are in the pirate's asset, but the owner's is also in the pirate's "original".
TEST_F(Dispute, PirateWhoRemarkedACopyLosesToTheOwner) {
  keygen("pirate");
  ASSERT_EQ(embed(p("published.obj"), p("pirated.obj"), "pirate", "PIRA", kMarch).code, 0);
  const std::vector<std::string> claims = {owner_claim(),
                                           claim("pirate", p("pirated.obj.cagemark.json"))};
  nlohmann::json d = dispute(p("pirated.obj"), claims, 0);
  EXPECT_EQ(d["verdict"]["first"], "owner") << d.dump(1);
  EXPECT_TRUE(claim_of(d, "owner")["mark_in_asset"]["detected"].get<bool>());
  EXPECT_TRUE(claim_of(d, "pirate")["mark_in_asset"]["detected"].get<bool>());
  EXPECT_TRUE(claim_of(d, "owner")["mark_in_other_originals"]["pirate"]["detected"].get<bool>());
  EXPECT_FALSE(claim_of(d, "pirate")["mark_in_other_originals"]["owner"]["detected"].get<bool>());
  EXPECT_TRUE(reasons(d).find("the signed times agree") != std::string::npos) << reasons(d);
  // The same on a noisy copy of the pirate's asset.
  ASSERT_EQ(cli({"attack", p("pirated.obj"), p("pirated_noisy.obj"), "--noise-sym", "0.0005",
                 "--seed", "3"})
                .code,
            0);
  d = dispute(p("pirated_noisy.obj"), claims, 0);
  EXPECT_EQ(d["verdict"]["first"], "owner") << d.dump(1);
  // Text output names the verdict too.
  std::vector<std::string> args = {"dispute", p("pirated.obj"), "--tsa-cert", tsa->ca_pem};
  for (const std::string& c : claims) {
    args.push_back("--claim");
    args.push_back(c);
  }
  const Result r = cli(args);
  EXPECT_EQ(r.code, 0);
  EXPECT_TRUE(r.out.find("VERDICT: first = owner") != std::string::npos) << r.out;
}

TEST_F(Dispute, UndecidedWhenTheEvidenceDoesNotDecide) {
  keygen("pirate");
  ASSERT_EQ(embed(p("published.obj"), p("pirated.obj"), "pirate", "PIRA", kMarch).code, 0);
  const std::vector<std::string> claims = {owner_claim(),
                                           claim("pirate", p("pirated.obj.cagemark.json"))};
  // The unmarked original carries neither claimant's mark.
  nlohmann::json d = dispute(blob, claims, 1);
  EXPECT_EQ(d["verdict"]["first"], "undecided");
  EXPECT_TRUE(reasons(d).find("no valid claim's mark is detected") != std::string::npos)
      << reasons(d);
  // The marks say the owner was first, but the owner's record was timestamped after the
  // pirate's (the owner timestamped late): contradictory evidence is not guessed at.
  tsa->set_time(kJune);
  Result r = cli({"timestamp", "request", p("published.obj.cagemark.json")});
  ASSERT_EQ(r.code, 0);
  write_file_atomic(p("late.tsr"), tsa->respond(r.out));
  ASSERT_EQ(cli({"timestamp", "attach", p("published.obj.cagemark.json"), p("late.tsr")}).code, 0);
  d = dispute(p("pirated.obj"), claims, 1);
  EXPECT_EQ(d["verdict"]["first"], "undecided") << d.dump(1);
  EXPECT_TRUE(reasons(d).find("contradictory evidence") != std::string::npos) << reasons(d);
  // One claim alone is not a dispute.
  r = cli({"dispute", p("pirated.obj"), "--claim", owner_claim()});
  EXPECT_EQ(r.code, 2);
}

// The decision rule on its own: times order claims the marks cannot; no times, no order.
TEST(DisputeRule, TimesDecideOnlyWhenVerifiedAndMarksDoNot) {
  ClaimResult a, b;
  a.id = "a";
  b.id = "b";
  for (ClaimResult* c : {&a, &b}) {
    c->signature_ok = true;
    c->digest_ok = true;
    c->mark_in_asset.detected = true;
    c->mark_in_other_originals[c == &a ? "b" : "a"] = MarkFinding{};
  }
  EXPECT_EQ(decide({a, b}).first, "undecided");
  a.time_verified = b.time_verified = true;
  a.signed_time = "2026-02-01T00:00:00Z";
  b.signed_time = "2026-01-01T00:00:00Z";
  EXPECT_EQ(decide({a, b}).first, "b");
  b.signed_time = a.signed_time;  // a tie
  EXPECT_EQ(decide({a, b}).first, "undecided");
  // Marks in both directions cancel out: no order from the marks.
  a.mark_in_other_originals["b"].detected = true;
  b.mark_in_other_originals["a"].detected = true;
  b.signed_time = "2026-01-01T00:00:00Z";
  EXPECT_EQ(decide({a, b}).first, "b");
  // A refused claim never wins, even alone in the asset.
  b.refused = true;
  b.refusal = "forged";
  a.mark_in_asset.detected = false;
  EXPECT_EQ(decide({a, b}).first, "undecided");
}
