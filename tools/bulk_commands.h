#pragma once
/// \file bulk_commands.h
/// Command bodies of the bulk features: batch `embed` into a registry, bulk `verify` with a
/// registry or record files, and `registry list|export|import`. No CLI11 here (cli.cpp parses).
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "bulk/batch_embed.h"
#include "bulk/bulk_verify.h"
#include "evidence/identity.h"
#include "pipeline/verify.h"

namespace cagemark {

/// Flags of `embed` that only the bulk path uses.
struct BulkEmbedArgs {
  std::string registry, files_from, messages_csv, recipient;
  bool fail_on_marked = false, sidecars = false, no_mark_check = false, no_copy = false;
  bool copy_links = false;
  bool jsonl = false;
  int jobs = 0;
};
/// True when `embed` takes the bulk path: the input is a folder, or --registry, --files-from,
/// --messages, --recipient or --jsonl is given.
bool embed_is_bulk(const std::string& input, const BulkEmbedArgs& a);
/// Batch embed (a folder) or one file marked and registered. `eo` carries the shared options
/// (key, watermark, ...); `message` is --message (may be empty when another source is given).
int cmd_embed_bulk(const BulkEmbedArgs& a, const EmbedOptions& eo, const std::string& message,
                   bool json, std::ostream& out, std::ostream& err);

/// Flags of `verify` that only the bulk path uses.
struct BulkVerifyArgs {
  std::vector<std::string> paths;
  std::string files_from, registry, report, shard;
  bool jsonl = false, exhaustive = false;
  int jobs = 0;
  std::size_t max_candidates = 8;
};
/// True when `verify` takes the bulk path: several suspects, a folder, --files-from,
/// --registry, --jsonl, --report or --shard. One suspect file with --record keeps the single
/// verify output.
bool verify_is_bulk(const BulkVerifyArgs& a);
int cmd_verify_bulk(const BulkVerifyArgs& a, const VerifyOptions& vo, bool json, std::ostream& out,
                    std::ostream& err);

int cmd_registry_list(const std::string& registry, bool json, std::ostream& out, std::ostream& err);
/// One `<id>-<asset>.cagemark.json` per record (the record text byte for byte, usable with
/// `verify --record`) plus `registry-index.jsonl` with each file's asset, recipient and time.
int cmd_registry_export(const std::string& registry, const std::string& dir, std::ostream& out,
                        std::ostream& err);
/// Authenticates and adds record files; asset and recipient come from a `registry-index.jsonl`
/// next to the file when it lists it, else the asset is the record's output path.
/// `signer`: signs the rows (required when the registry is signed).
int cmd_registry_import(const std::string& registry, const std::vector<std::string>& files,
                        const Bytes& key, bool json, std::ostream& out, std::ostream& err,
                        std::shared_ptr<const IdentityKey> signer = nullptr);

}  // namespace cagemark
