#include "core/key_text.h"

#include <sys/stat.h>

#include "core/error.h"
#include "core/file_io.h"

namespace cagemark {

Bytes key_from_text(std::string text, const std::string& origin) {
  while (!text.empty() &&
         (text.back() == '\n' || text.back() == '\r' || text.back() == ' ' || text.back() == '\t'))
    text.pop_back();
  if (text.size() < kMinKeyBytes)
    throw UsageError("the key from " + origin + " is " + std::to_string(text.size()) +
                     " bytes; at least " + std::to_string(kMinKeyBytes) + " are needed");
  return Bytes(text.begin(), text.end());
}

Bytes read_key_file(const std::string& path, bool* group_readable) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw UsageError("cannot read key file '" + path + "': no such file");
  if (group_readable) *group_readable = (st.st_mode & 077) != 0;
  std::string text;
  try {
    text = read_file(path, 1 << 16);
  } catch (const InputError&) {
    throw UsageError("cannot read key file '" + path + "' (at most 64 KiB)");
  }
  return key_from_text(std::move(text), "key file '" + path + "'");
}

}  // namespace cagemark
