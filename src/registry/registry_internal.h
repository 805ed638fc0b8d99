#pragma once
/// \file registry_internal.h
/// Shared between the registry's translation units (registry.cpp, log.cpp); not a public API.
#include <string>

#include "registry/registry.h"
#include "registry/sqlite_db.h"

namespace cagemark {

/// Columns read by entry_of, in its order.
extern const char* kEntryColumns;
RegistryEntry entry_of(const Statement& s);
/// The refusal for a schema 1 registry, saying how to move its records into a new one.
std::string legacy_message(const std::string& path);
/// Now, UTC, ISO 8601 to the second.
std::string utc_now();

}  // namespace cagemark
