// The evidence commands: `keygen`, `record check`, `timestamp request|attach`, `registry
// check|head` and `dispute` — flags -> options -> one library call each (docs/threat-model.md).
// The evidence flags of embed and verify are in cli_mark.cpp.
#include <cstdio>
#include <memory>
#include <sstream>

#include "cli_app.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "dispute/dispute.h"
#include "evidence/identity.h"
#include "evidence/timestamp.h"
#include "key.h"
#include "record/record.h"
#include "registry/registry.h"

namespace cagemark::cli {

namespace {

/// Every flag of the evidence commands, as parsed (one command runs per process).
struct State {
  std::string prefix;  // keygen
  std::string record, response, output, public_key, registry, tsa_url, key_file;
  std::vector<std::string> args;  // registry: [DB]
  std::vector<std::string> tsa_certs;
  bool json = false;
  std::string asset;  // dispute
  std::vector<std::string> claims;
  double threshold = kDefaultThreshold;
  std::string align = "affine";
  /// The registry: --registry DB, else the first positional (as the other registry commands).
  std::string registry_path(const char* usage) const {
    if (!registry.empty() && args.empty()) return registry;
    if (registry.empty() && args.size() == 1) return args[0];
    throw UsageError(std::string("usage: ") + usage);
  }
};

const char* kTsaCertHelp =
    "PEM file of a TSA certificate to trust (its CA, or the TSA's own certificate); repeat for "
    "several. "
    "The timestamp token must chain to one of them";

/// `--claim id=NAME,record=PATH,key=KEYFILE[,public-key=PEM][,tsa-cert=PEM]`.
Claim parse_claim(const std::string& spec, std::ostream& err) {
  Claim c;
  std::string key_file;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw UsageError("--claim takes key=value pairs separated by commas, got '" + item + "'");
    const std::string k = item.substr(0, eq), v = item.substr(eq + 1);
    if (k == "id")
      c.id = v;
    else if (k == "record")
      c.record = v;
    else if (k == "key")
      key_file = v;
    else if (k == "public-key")
      c.public_key = v;
    else if (k == "tsa-cert")
      c.tsa_certs.push_back(v);
    else
      throw UsageError("--claim: unknown field '" + k +
                       "' (id, record, key, public-key, tsa-cert)");
  }
  if (c.record.empty() || key_file.empty())
    throw UsageError("--claim needs record=PATH and key=KEYFILE: '" + spec + "'");
  if (c.id.empty()) c.id = c.record;
  c.key = load_key(key_file, err);
  return c;
}

std::string yes_no(bool b) { return b ? "ok" : "FAILED"; }

int cmd_keygen(const std::string& prefix, bool json, std::ostream& out) {
  if (prefix.empty()) throw UsageError("keygen needs a PREFIX (e.g. keys/acme)");
  const std::string key_path = prefix + ".key", priv_path = prefix + ".ed25519.pem",
                    pub_path = prefix + ".ed25519.pub.pem";
  for (const std::string& p : {key_path, priv_path, pub_path})
    if (std::FILE* f = std::fopen(p.c_str(), "rb")) {
      std::fclose(f);
      throw OutputError("'" + p +
                        "' exists; keygen never overwrites a key (choose another PREFIX)");
    }
  const Bytes wm = random_bytes(32);
  const IdentityKey id = IdentityKey::generate();
  write_file_new(key_path, to_hex(wm.data(), wm.size()) + "\n", 0600);
  write_file_new(priv_path, id.private_pem(), 0600);
  write_file_new(pub_path, id.public_pem(), 0644);
  if (json) {
    out << nlohmann::json({{"watermark_key", key_path},
                           {"signing_key", priv_path},
                           {"public_key", pub_path},
                           {"fingerprint", id.fingerprint()}})
               .dump(2)
        << "\n";
  } else {
    out << "watermark key (secret, 0600):   " << key_path << "\n"
        << "signing key (secret, 0600):     " << priv_path << "\n"
        << "public key (share it):          " << pub_path << "\n"
        << "public key fingerprint:         " << id.fingerprint() << "\n";
  }
  return 0;
}

int cmd_record_check(const State& s, std::ostream& out) {
  if (s.public_key.empty())
    throw UsageError("record check needs --public-key PUB (the owner's public key)");
  const IdentityKey pub = IdentityKey::load_public(s.public_key);
  const RecordCheck c = check_record(read_file(s.record, limits().max_file_bytes), pub, s.tsa_certs,
                                     limits().max_json_depth);
  if (s.json) {
    nlohmann::json j = c.to_json();
    j["record"] = s.record;
    out << j.dump(2) << "\n";
  } else {
    out << (c.ok() ? "RECORD OK" : "RECORD REFUSED") << "  " << s.record << "\n"
        << "  digest:    " << c.digest << "\n"
        << "  signature: " << c.signature
        << (c.fingerprint.empty() ? "" : " (key " + c.fingerprint + ")") << "\n"
        << "  timestamp: " << c.timestamp
        << (c.signed_time.empty() ? "" : ", signed time " + c.signed_time) << "\n";
  }
  return c.ok() ? 0 : static_cast<int>(ExitCode::Record);
}

int cmd_timestamp_request(const std::string& record, std::ostream& out) {
  const Record r = parse_record_unauthenticated(read_file(record, limits().max_file_bytes),
                                                limits().max_json_depth);
  if (r.format_version < 2)
    throw RecordError(
        "a format 1 record cannot be timestamped; re-mark the original with this cagemark");
  out << make_timestamp_request(timestamp_imprint(r)).der << std::flush;
  return 0;
}

int cmd_timestamp_attach(const State& s, std::ostream& out) {
  const std::string text = read_file(s.record, limits().max_file_bytes);
  const Record r = parse_record_unauthenticated(text, limits().max_json_depth);
  const TimestampToken token =
      token_from_response(read_file(s.response, 1 << 20), timestamp_imprint(r));
  if (!s.tsa_certs.empty()) {
    const std::string why = verify_token(token.der, timestamp_imprint(r), s.tsa_certs);
    if (!why.empty()) throw RecordError(why);
  }
  const std::string target = s.output.empty() ? s.record : s.output;
  write_file_atomic(target, attach_timestamp(text, token.der));
  out << "timestamp of " << token.time
      << (s.tsa_certs.empty() ? " (chain not checked: no --tsa-cert)" : " (verified)")
      << " attached to " << target << "\n";
  return 0;
}

int cmd_registry_check(const State& s, std::ostream& out) {
  const std::string db = s.registry_path("cagemark registry check DB | --registry DB");
  std::optional<IdentityKey> pub;
  if (!s.public_key.empty()) pub = IdentityKey::load_public(s.public_key);
  std::FILE* f = std::fopen(db.c_str(), "rb");
  if (!f) throw UsageError("registry '" + db + "' does not exist");
  std::fclose(f);
  Registry reg(db, false);
  const RegistryCheck c = reg.check(pub ? &*pub : nullptr, s.tsa_certs);
  if (s.json) {
    nlohmann::json j = c.to_json();
    j["registry"] = db;
    out << j.dump(2) << "\n";
  } else {
    out << (c.ok() ? "REGISTRY OK" : "REGISTRY TAMPERED") << "  " << db << ": " << c.rows
        << " rows, " << c.signed_rows << " signed" << (c.signer.empty() ? "" : " by " + c.signer)
        << ", head " << c.head_hash << "\n";
    if (c.heads)
      out << "  " << c.heads << " heads, " << c.heads_timestamped << " timestamped"
          << (c.last_timestamp.empty() ? "" : ", newest " + c.last_timestamp) << "\n";
    for (const RegistryProblem& p : c.problems) {
      out << "  ";
      if (p.seq) out << "row " << p.seq << " ";
      if (p.record_id)
        out << "(record " << p.record_id << (p.asset.empty() ? "" : ", asset " + p.asset) << ") ";
      out << p.what << "\n";
    }
    for (const std::string& n : c.notes) out << "  note: " << n << "\n";
  }
  return c.ok() ? 0 : static_cast<int>(ExitCode::Record);
}

int cmd_registry_head(const State& s, std::ostream& out) {
  Registry reg(s.registry_path("cagemark registry head DB | --registry DB"), false);
  if (!s.key_file.empty())
    reg.set_signer(std::make_shared<IdentityKey>(IdentityKey::load_private(s.key_file)));
  reg.write_head(s.tsa_url);
  const RegistryCheck c = reg.check();
  out << "head over " << c.rows << " rows written: " << c.head_hash
      << (s.tsa_url.empty() ? "" : ", timestamped by " + s.tsa_url) << "\n";
  return 0;
}

void print_finding(std::ostream& out, const MarkFinding& f) {
  out << (f.detected ? "yes" : "no") << " (" << f.bits_matched << "/" << f.bits_total << ", p "
      << f.false_alarm_probability << ")";
}

int cmd_dispute(const State& s, std::ostream& out, std::ostream& err) {
  DisputeOptions o;
  o.asset = s.asset;
  for (const std::string& c : s.claims) o.claims.push_back(parse_claim(c, err));
  o.tsa_certs = s.tsa_certs;
  o.threshold = s.threshold;
  o.align = parse_align(s.align);
  const DisputeReport r = run_dispute(o);
  if (s.json) {
    out << r.to_json().dump(2) << "\n";
  } else {
    out << "DISPUTE over " << r.asset << "\n";
    for (const ClaimResult& c : r.claims) {
      out << "  claim " << c.id << " (" << c.record << ")"
          << (c.refused ? ": REFUSED — " + c.refusal : "") << "\n";
      if (c.refused) continue;
      out << "    digest " << yes_no(c.digest_ok) << ", signature "
          << (c.signature_ok ? "ok" : c.signature) << ", signed time "
          << (c.time_verified ? c.signed_time : "none (" + c.timestamp + ")")
          << "\n    mark in the asset: ";
      print_finding(out, c.mark_in_asset);
      out << "\n";
      for (const auto& [other, f] : c.mark_in_other_originals) {
        out << "    mark in " << other << "'s original: ";
        print_finding(out, f);
        out << "\n";
      }
    }
    out << "VERDICT: "
        << (r.verdict.first == "undecided" ? std::string("undecided")
                                           : "first = " + r.verdict.first)
        << "\n";
    for (const std::string& why : r.verdict.reasons) out << "  - " << why << "\n";
  }
  return r.verdict.first == "undecided" ? static_cast<int>(ExitCode::NotDetected) : 0;
}

}  // namespace

void add_evidence_commands(CLI::App& app, Commands& commands) {
  auto st = std::make_shared<State>();
  State& s = *st;
  auto add = [&](CLI::App* c, Action a) { commands.push_back({c, std::move(a)}); };

  CLI::App* keygen = app.add_subcommand(
      "keygen", "Make a secret watermark key and an Ed25519 identity key pair (never overwrites)");
  keygen
      ->add_option("prefix", s.prefix,
                   "Writes PREFIX.key (watermark key, 0600), PREFIX.ed25519.pem (signing key, "
                   "0600), PREFIX.ed25519.pub.pem (public key)")
      ->required();
  keygen->add_flag("--json", s.json, "Print JSON");
  add(keygen,
      [st](std::ostream& out, std::ostream&) { return cmd_keygen(st->prefix, st->json, out); });

  CLI::App* record = app.add_subcommand("record", "Records: check one without the watermark key");
  record->require_subcommand(1);
  CLI::App* check = record->add_subcommand("check",
                                           "Check a record's digests, signature and timestamp with "
                                           "the owner's public key (exit 0 ok, 4 refused)");
  check->add_option("record", s.record, "Record file (.cagemark.json)")->required();
  check->add_option("--public-key", s.public_key, "The owner's public key (PEM)")->required();
  check->add_option("--tsa-cert", s.tsa_certs, kTsaCertHelp)->allow_extra_args(false);
  check->add_flag("--json", s.json, "Print JSON");
  add(check, [st](std::ostream& out, std::ostream&) { return cmd_record_check(*st, out); });

  CLI::App* ts =
      app.add_subcommand("timestamp", "RFC 3161 timestamps for records made without --tsa-url");
  ts->require_subcommand(1);
  CLI::App* request = ts->add_subcommand(
      "request",
      "Write a timestamp request (DER .tsq) for a record to stdout: send it to any RFC 3161 TSA");
  request->add_option("record", s.record, "Record file")->required();
  add(request,
      [st](std::ostream& out, std::ostream&) { return cmd_timestamp_request(st->record, out); });
  CLI::App* attach =
      ts->add_subcommand("attach", "Attach a TSA's response (DER .tsr) to the record it answers");
  attach->add_option("record", s.record, "Record file (rewritten, unless --output)")->required();
  attach->add_option("response", s.response, "The TSA's response (.tsr) or a bare token")
      ->required();
  attach->add_option("--output,-o", s.output, "Write the timestamped record here instead");
  attach->add_option("--tsa-cert", s.tsa_certs, kTsaCertHelp)->allow_extra_args(false);
  add(attach, [st](std::ostream& out, std::ostream&) { return cmd_timestamp_attach(*st, out); });

  CLI::App* registry = app.get_subcommand("registry");
  CLI::App* rcheck = registry->add_subcommand(
      "check",
      "Check the registry's hash chain, signatures and heads: finds edited, deleted, reordered or "
      "inserted rows (exit 0 ok, 4 tampered)");
  rcheck->add_option("--registry", s.registry, "Registry file (SQLite; or the first positional)");
  rcheck->add_option("args", s.args, "[DB]");
  rcheck->add_option("--public-key", s.public_key,
                     "The owner's public key (default: the key the registry names)");
  rcheck->add_option("--tsa-cert", s.tsa_certs, kTsaCertHelp)->allow_extra_args(false);
  rcheck->add_flag("--json", s.json, "Print JSON");
  add(rcheck, [st](std::ostream& out, std::ostream&) { return cmd_registry_check(*st, out); });
  CLI::App* head = registry->add_subcommand(
      "head", "Write a signed head over the whole log, timestamped with --tsa-url");
  head->add_option("--registry", s.registry, "Registry file (SQLite; or the first positional)");
  head->add_option("args", s.args, "[DB]");
  head->add_option("--signing-key", s.key_file, "Ed25519 private key that signs the head");
  head->add_option("--tsa-url", s.tsa_url, "RFC 3161 TSA to timestamp the head");
  add(head, [st](std::ostream& out, std::ostream&) { return cmd_registry_head(*st, out); });

  CLI::App* dispute =
      app.add_subcommand("dispute",
                         "Decide who marked an asset first from the claimants' records, disclosed "
                         "keys and signed times (exit 0 decided, 1 undecided)");
  dispute->add_option("asset", s.asset, "The disputed asset")->required();
  dispute
      ->add_option("--claim", s.claims,
                   "One claim: id=NAME,record=REC,key=KEYFILE[,public-key=PUB][,tsa-cert=PEM]; "
                   "give two or more")
      ->required()
      ->allow_extra_args(false);
  dispute->add_option("--tsa-cert", s.tsa_certs, kTsaCertHelp)->allow_extra_args(false);
  dispute
      ->add_option("--max-false-alarm", s.threshold,
                   "A mark counts as found below this false-alarm probability")
      ->default_val(kDefaultThreshold);
  dispute->add_option("--align", s.align, "As for verify")
      ->default_val("affine")
      ->check(CLI::IsMember({"affine", "similarity", "none"}));
  dispute->add_flag("--json", s.json,
                    "Print JSON: claims[] {mark_in_asset, mark_in_other_originals, signed_time, "
                    "signature_ok, digest_ok}, verdict {first, reasons}");
  add(dispute, [st](std::ostream& out, std::ostream& err) { return cmd_dispute(*st, out, err); });
}

}  // namespace cagemark::cli
