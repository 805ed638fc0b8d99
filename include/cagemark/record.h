#pragma once
/// \file record.h
/// Reading a reference record.
#include <cstddef>
#include <string>
#include <vector>

#include "cagemark/key.h"

namespace cagemark::api {

/// One marked cage of a record.
struct RecordCage {
  std::string label;  ///< where it is in the asset ("mesh 0 'Duck'", "/World/Cube")
  std::size_t vertices = 0;
  std::size_t faces = 0;
  std::string message_hex;  ///< the embedded message
  std::size_t bits = 0;
};

/// An authenticated record.
struct RecordInfo {
  int format_version = 0;
  std::string key_id;
  std::string asset_format;  ///< "obj", "glb", ...
  std::string output_path;   ///< the marked asset the record was written for
  std::vector<RecordCage> cages;
};

/// Reads and authenticates a record with the key that made it. Error (exit code 4) when the
/// file is not a record, was tampered with, made with another key or by a newer version.
RecordInfo read_record(const std::string& path, const Key& key);

}  // namespace cagemark::api
