#pragma once
/// \file fuzz_registry.h
/// Body of the registry target (fuzz_registry.cpp; replayed by tests/test_fuzz_replay.cpp).
// A registry is an SQLite file anyone may hand to `verify --registry` or `registry list`: the
// input bytes are written as one, opened as a registry, and every read the commands make is
// run on it — entries, record texts (authenticated: the seeds are made with the fuzz key),
// hash lookups, candidate queries. A damaged or hand-made file must be refused with a
// cagemark::Error other than InternalError (fuzz_common.h), never crash, hang or leak.
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "fuzz/fuzz_common.h"
#include "fuzz/fuzz_record.h"
#include "registry/registry.h"

namespace cagemark::fuzz {

/// One input: written to a private temporary file (with no -wal/-shm left from the last run).
inline void fuzz_registry(const std::uint8_t* data, std::size_t size) {
  init();
  namespace fs = std::filesystem;
  static const fs::path dir =
      fs::temp_directory_path() / ("cagemark-fuzz-registry-" + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir, ec);
  const std::string path = (dir / "r.db").string();
  {
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  guarded([&] {
    Registry reg(path, /*create=*/false);
    (void)reg.size();
    const std::string kid = key_id(fuzz_key());
    (void)reg.size(kid);
    const std::vector<RegistryEntry> all = reg.list();
    for (std::size_t i = 0; i < all.size() && i < 4; ++i) {
      const RegistryEntry& e = all[i];
      (void)reg.entry(e.id);
      guarded([&] { (void)parse_record(reg.record_text(e.id), fuzz_key()); });
      (void)reg.find_by_output_sha256(e.key_id, e.output_sha256);
      (void)reg.find_by_input_sha256(e.key_id, e.input_sha256);
      (void)reg.candidates_by_output(e.key_id, e.output_sha256);
    }
    for (const CageCandidate& g : reg.all_groups(kid)) {
      (void)reg.group(kid, g.group_key);
      break;
    }
    SurfaceSignature s;
    s.f = {0.5, 0.5, 0.5, 0.5};
    VertexSignature v;
    v.vertices = 162;
    v.faces = 320;
    v.valid = true;
    v.skewness = 0.1;
    v.kurtosis = 2.0;
    (void)reg.candidates(kid, s, v, SignatureTolerance{}, 8);
  });
  fs::remove_all(dir, ec);
}

}  // namespace cagemark::fuzz
