#pragma once
/// \file cagemark.h
/// The public C++ API of cagemark: mark assets, verify suspects, read records and assets.
///
/// Link `cagemark::cagemark` (CMake: `find_package(cagemark)`; pkg-config: `cagemark`). The
/// headers use only the C++17 standard library; every third-party type stays inside the shared
/// library. Each call is what the matching CLI command does (`cagemark embed`, `verify`,
/// `inspect`, `convert`), with the same defaults; the `json` fields carry the CLI's `--json`
/// report (documented in docs/cli.md) for everything the structs do not name.
///
/// Errors are thrown as cagemark::api::Error (error.h), whose exit_code() is the CLI's.
/// "No mark detected" is a result (VerifyResult::detected false), never an error.
/// Calls are thread-safe for distinct files.
#include "cagemark/asset.h"
#include "cagemark/error.h"
#include "cagemark/key.h"
#include "cagemark/mark.h"
#include "cagemark/record.h"

namespace cagemark::api {

/// Library version, e.g. "0.2.0".
const char* version() noexcept;

}  // namespace cagemark::api
