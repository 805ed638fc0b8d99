#include "key.h"

#include <cstdlib>

#include "core/error.h"
#include "core/file_io.h"
#include "core/key_text.h"

namespace cagemark {

Bytes load_key(const std::string& key_file, std::ostream& warn) {
  if (!key_file.empty()) {
    bool group_readable = false;
    Bytes key = read_key_file(key_file, &group_readable);
    if (group_readable)
      warn << "cagemark: warning: key file '" << key_file
           << "' is readable by group or others; restrict it with chmod 600\n";
    protect_file(key_file, kKeyFileRole);  // no output may replace it (core/file_io.h)
    return key;
  }
  if (const char* env = std::getenv("CAGEMARK_KEY"); env && *env)
    return key_from_text(env, "CAGEMARK_KEY");
  throw UsageError(
      "no key: pass --key-file PATH or set CAGEMARK_KEY (e.g. "
      "`head -c 32 /dev/urandom | base64 > key && chmod 600 key`)");
}

}  // namespace cagemark
