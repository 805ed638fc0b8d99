#pragma once
/// \file fuzz_common.h
/// What the libFuzzer targets share: the rule for a finding, and the limits they run under.
///
/// A reader may refuse hostile input only with a cagemark::Error other than InternalError (the
/// CLI's exit codes 2-6, with a message). Anything else is a finding and aborts, so libFuzzer
/// saves the input: InternalError (a bug by definition), any other exception escaping a library
/// (nlohmann::json type errors, std::out_of_range, ...: the CLI would only say "internal
/// error"), a failed round-trip invariant, and of course every sanitizer report, timeout, leak
/// and allocation over libFuzzer's -malloc_limit_mb.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "core/limits.h"

namespace cagemark::fuzz {

#ifdef CAGEMARK_FUZZ_REPLAY
/// Replay mode (tests/test_fuzz_replay.cpp): a finding is an exception the test reports.
struct Finding : std::runtime_error {
  using std::runtime_error::runtime_error;
};
[[noreturn]] inline void finding(const char* kind, const char* detail) {
  throw Finding(std::string(kind) + ": " + detail);
}
#else
[[noreturn]] inline void finding(const char* kind, const char* detail) {
  std::fprintf(stderr, "cagemark fuzz finding: %s: %s\n", kind, detail);
  std::abort();
}
#endif

/// Runs f; clean refusals pass, everything else is a finding.
template <class F>
void guarded(F&& f) {
  try {
    f();
#ifdef CAGEMARK_FUZZ_REPLAY
  } catch (const Finding&) {
    throw;
#endif
  } catch (const InternalError& e) {
    finding("InternalError", e.what());
  } catch (const Error&) {
    // A clear refusal with an exit code: what hostile input must get.
  } catch (const std::exception& e) {
    finding("exception escaping cagemark's error model", e.what());
  }
}

/// An invariant that must hold whenever the input was accepted.
inline void require(bool ok, const char* what) {
  if (!ok) finding("invariant", what);
}

/// Limits well below the defaults, so that the fuzzer explores refusals quickly and no accepted
/// input can legitimately need more than libFuzzer's default 2 GiB RSS.
inline Limits fuzz_limits() {
  Limits l;
  l.max_file_bytes = std::size_t(16) << 20;
  l.max_vertices = 200'000;
  l.max_faces = 400'000;
  l.max_face_indices = 1'600'000;
  l.max_buffer_bytes = std::size_t(64) << 20;
  l.max_json_depth = 64;
  l.max_meshes = 256;
  return l;
}

/// Applies fuzz_limits() once, before the first input (replay tests hold a ScopedLimits).
inline void init() {
#ifndef CAGEMARK_FUZZ_REPLAY
  static const bool done = (set_limits(fuzz_limits()), true);
  (void)done;
#endif
}

inline std::string as_string(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace cagemark::fuzz
