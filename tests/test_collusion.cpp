// Collusion-aware identification: the exact code-word score tail, and naming the recipients
// whose copies were averaged.
#include <gtest/gtest.h>

#include <cmath>

#include "bulk/collusion.h"
#include "bulk/inputs.h"
#include "formats/cage_io.h"
#include "test_env.h"
#include "watermark/codec.h"
#include "watermark/mark.h"
#include "watermark/plan.h"

using namespace cagemark;

namespace {

Plan small_plan(CodeKind code, std::size_t bits) {
  WatermarkOptions o;
  o.bits = bits;
  o.code = code;
  o.rate_inverse = 2;
  Plan p = resolve_code(o, 200, 1, 60, true);
  p.salt = "0123abcd";
  return p;
}

std::vector<double> pm1(const Bits& b) {
  std::vector<double> x(b.size());
  for (std::size_t i = 0; i < b.size(); ++i) x[i] = b[i] ? 1.0 : -1.0;
  return x;
}

Bits from_index(std::size_t v, std::size_t k) {
  Bits b(k);
  for (std::size_t i = 0; i < k; ++i) b[i] = static_cast<std::uint8_t>((v >> i) & 1);
  return b;
}

/// The recipients of one asset: messages derived from ids as batch embed does.
struct Recipients {
  std::vector<std::int64_t> ids;
  std::vector<std::string> hex;
  std::vector<Bits> bits;
};
Recipients recipients(const Bytes& key, std::size_t n) {
  Recipients r;
  for (std::size_t i = 0; i < n; ++i) {
    const Bits b = recipient_message(key, "recipient-" + std::to_string(i), 32);
    r.ids.push_back(static_cast<std::int64_t>(i + 1));
    r.hex.push_back(bits_to_hex(b));
    r.bits.push_back(b);
  }
  return r;
}

/// The recipients as the members of one bulk-identification group.
std::vector<CageCandidate> members_of(const Recipients& r) {
  std::vector<CageCandidate> members;
  for (std::size_t i = 0; i < r.ids.size(); ++i) {
    CageCandidate m;
    m.record_id = r.ids[i];
    m.message_hex = r.hex[i];
    members.push_back(m);
  }
  return members;
}

Cage load(const std::string& rel) {
  Cage c = read_cage(test::data_path(rel)).cage;
  resolve_default_scheme(c);
  return c;
}

/// Average of the copies of the given recipients (weights w, summing to 1).
Positions average(const Cage& c, const Prepared& p, const Recipients& r, const Bytes& key,
                  const std::vector<std::size_t>& who, const std::vector<double>& w) {
  Positions sum = Positions::Zero(c.positions.rows(), 3);
  for (std::size_t i = 0; i < who.size(); ++i)
    sum += w[i] * embed_positions(c, p, r.bits[who[i]], key);
  return sum;
}

std::vector<std::int64_t> named_ids(const CollusionReport& rep) {
  std::vector<std::int64_t> out;
  for (const Colluder& c : rep.named) out.push_back(c.record_id);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST(CodewordTail, EqualsTheExhaustiveCountOverAllMessages) {
  DetRng rng(9);
  const Bytes key = rng.bytes(32);
  for (CodeKind code : {CodeKind::Convolutional, CodeKind::Repetition}) {
    const Plan plan = small_plan(code, 10);
    const KeyedTables t = keyed_tables(plan, key, Bits(plan.bits, 0));
    std::vector<double> r(plan.code_length);
    for (double& v : r) v = rng.uniform(-1.0, 1.0);
    const CodewordTail tail(plan, r);
    std::vector<double> p(1024);
    for (std::size_t m = 0; m < p.size(); ++m)
      p[m] = tail.tail(pm1(encode_message(plan, from_index(m, 10), t)));
    // tail() decreases with the score, so P[score(X) >= score(x)] counts the messages whose tail
    // is at most x's.
    for (std::size_t m = 0; m < p.size(); m += 37) {
      const double count = static_cast<double>(
          std::count_if(p.begin(), p.end(), [&](double q) { return q <= p[m]; }));
      EXPECT_NEAR(p[m], count / 1024.0, 1e-12) << code_name(code) << " message " << m;
    }
    // The message whose code word is r's sign alone has the largest score.
    EXPECT_GE(*std::max_element(p.begin(), p.end()), 1.0 - 1e-12);
    EXPECT_GE(*std::min_element(p.begin(), p.end()), 1.0 / 1024 - 1e-15);
  }
}

TEST(Collusion, AveragedCopiesNameTheirRecipientsAndNoInnocent) {
  CAGEMARK_REQUIRE_DATA("opensubdiv/catmark_helmet.obj");
  const Cage c = load("opensubdiv/catmark_helmet.obj");
  DetRng rng(21);
  const Bytes key = rng.bytes(32);
  WatermarkOptions o;
  o.layout = LayoutChoice::Spectral;
  const Prepared p = prepare_cage(c, o);
  const Recipients r = recipients(key, 100);
  auto test = [&](const std::vector<std::size_t>& who, const std::vector<double>& w) {
    const Extraction e =
        extract(p.plan, p.analysis, average(c, p, r, key, who, w), key, r.bits[who[0]]);
    return test_collusion(p.plan, key, {e.soft}, r.ids, r.hex, 100.0);
  };
  // One copy: its recipient alone.
  EXPECT_EQ(named_ids(test({17}, {1.0})), std::vector<std::int64_t>({18}));
  // Two: both, and nobody else; also with unequal weights.
  for (auto pair : {std::vector<std::size_t>{3, 40}, {8, 9}, {55, 99}}) {
    const CollusionReport rep = test(pair, {0.5, 0.5});
    EXPECT_EQ(named_ids(rep), std::vector<std::int64_t>({static_cast<std::int64_t>(pair[0] + 1),
                                                         static_cast<std::int64_t>(pair[1] + 1)}));
    for (const Colluder& col : rep.named) EXPECT_LT(col.false_alarm_probability, 1e-6);
  }
  EXPECT_EQ(named_ids(test({3, 40}, {0.7, 0.3})), std::vector<std::int64_t>({4, 41}));
  // Three: at least one, only colluders.
  for (auto trio : {std::vector<std::size_t>{1, 2, 3}, {10, 50, 90}, {4, 33, 71}}) {
    const std::vector<std::int64_t> named = named_ids(test(trio, {1.0 / 3, 1.0 / 3, 1.0 / 3}));
    EXPECT_GE(named.size(), 1u);
    for (std::int64_t id : named)
      EXPECT_TRUE(std::find(trio.begin(), trio.end(), static_cast<std::size_t>(id - 1)) !=
                  trio.end())
          << id;
  }
}

TEST(Collusion, UnmarkedCopyNamesNobody) {
  const Cage c = load("opensubdiv/catmark_helmet.obj");
  DetRng rng(22);
  const Bytes key = rng.bytes(32);
  WatermarkOptions o;
  o.layout = LayoutChoice::Spectral;
  const Prepared p = prepare_cage(c, o);
  const Recipients r = recipients(key, 100);
  // A noisy unmarked copy: soft values are noise only.
  Positions noisy = c.positions;
  const double side = bounding_box(c.positions).largest_side();
  for (Eigen::Index i = 0; i < noisy.rows(); ++i)
    for (int k = 0; k < 3; ++k) noisy(i, k) += rng.uniform(-0.003, 0.003) * side;
  const Extraction e = extract(p.plan, p.analysis, noisy, key, r.bits[0]);
  const CollusionReport rep = test_collusion(p.plan, key, {e.soft}, r.ids, r.hex, 100.0);
  EXPECT_TRUE(rep.tested);
  EXPECT_TRUE(rep.named.empty());
}

TEST(Collusion, InvariantMarksOfASymmetricCage) {
  const Cage c = load("opensubdiv/catmark_pawn.obj");
  DetRng rng(23);
  const Bytes key = rng.bytes(32);
  WatermarkOptions o;
  o.layout = LayoutChoice::Invariant;
  const Prepared p = prepare_cage(c, o);
  ASSERT_EQ(p.plan.layout, Layout::Invariant);
  const Recipients r = recipients(key, 100);
  const Extraction e =
      extract(p.plan, p.analysis, average(c, p, r, key, {5, 60}, {0.5, 0.5}), key, r.bits[5]);
  // The two marks read as one; the collusion test takes the spectral mark's values of it.
  ASSERT_EQ(e.part, MarkPart::Joint);
  EXPECT_EQ(named_ids(test_collusion(spectral_part(p.plan), key, {part_soft(e, MarkPart::Spectral)},
                                     r.ids, r.hex, 100.0)),
            std::vector<std::int64_t>({6, 61}));
  // What bulk identification runs: the group's test picks the part itself.
  const std::vector<CageCandidate> members = members_of(r);
  EXPECT_EQ(named_ids(test_group_collusion(p.plan, key, {e}, members, 100.0, 1e-6)),
            std::vector<std::int64_t>({6, 61}));
}

TEST(Collusion, DefaultLayoutOfSymmetricCagesAmongAThousandRecipients) {
  // The default (symmetry-aware) layout of a surface of revolution: averages of 2 and 3 of 1,000
  // recipients' copies, through bulk identification's group test. Pairs name both colluders,
  // trios at least one, nobody else is named.
  for (const char* file : {"opensubdiv/catmark_rook.obj", "opensubdiv/catmark_pawn.obj"}) {
    const Cage c = load(file);
    DetRng rng(31);
    const Bytes key = rng.bytes(32);
    const Prepared p = prepare_cage(c, WatermarkOptions{});
    ASSERT_EQ(p.plan.layout, Layout::Invariant) << file;
    const Recipients r = recipients(key, 1000);
    const std::vector<CageCandidate> members = members_of(r);
    auto named = [&](const std::vector<std::size_t>& who) {
      const std::vector<double> w(who.size(), 1.0 / static_cast<double>(who.size()));
      const Extraction e =
          extract(p.plan, p.analysis, average(c, p, r, key, who, w), key, r.bits[who[0]]);
      return named_ids(test_group_collusion(p.plan, key, {e}, members, 1000.0, 1e-6));
    };
    for (std::size_t t = 0; t < 4; ++t) {
      const std::size_t a = (t * 97 + 13) % 1000, b = (t * 97 + 344) % 1000,
                        d = (t * 97 + 675) % 1000;
      EXPECT_EQ(named({a, b}), std::vector<std::int64_t>({static_cast<std::int64_t>(a + 1),
                                                          static_cast<std::int64_t>(b + 1)}))
          << file << " pair " << t;
      const std::vector<std::int64_t> trio = named({a, b, d});
      EXPECT_GE(trio.size(), 1u) << file << " trio " << t;
      for (std::int64_t id : trio)
        EXPECT_TRUE(id == static_cast<std::int64_t>(a + 1) ||
                    id == static_cast<std::int64_t>(b + 1) ||
                    id == static_cast<std::int64_t>(d + 1))
            << file << " innocent " << id;
    }
  }
}
