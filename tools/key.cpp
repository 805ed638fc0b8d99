#include "key.h"

#include <sys/stat.h>

#include <cstdlib>

#include "core/error.h"
#include "core/file_io.h"

namespace cagemark {

Bytes load_key(const std::string& key_file, std::ostream& warn) {
  std::string text;
  std::string origin;
  if (!key_file.empty()) {
    struct stat st {};
    if (::stat(key_file.c_str(), &st) != 0)
      throw UsageError("cannot read key file '" + key_file + "': no such file");
    if (st.st_mode & 077)
      warn << "cagemark: warning: key file '" << key_file
           << "' is readable by group or others; restrict it with chmod 600\n";
    try {
      text = read_file(key_file, 1 << 16);
    } catch (const InputError&) {
      throw UsageError("cannot read key file '" + key_file + "' (at most 64 KiB)");
    }
    origin = "key file '" + key_file + "'";
    protect_file(key_file, kKeyFileRole);  // no output may replace it (core/file_io.h)
  } else if (const char* env = std::getenv("CAGEMARK_KEY"); env && *env) {
    text = env;
    origin = "CAGEMARK_KEY";
  } else {
    throw UsageError("no key: pass --key-file PATH or set CAGEMARK_KEY (e.g. "
                     "`head -c 32 /dev/urandom | base64 > key && chmod 600 key`)");
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' ' ||
                           text.back() == '\t'))
    text.pop_back();
  if (text.size() < kMinKeyBytes)
    throw UsageError("the key from " + origin + " is " + std::to_string(text.size()) +
                     " bytes; at least " + std::to_string(kMinKeyBytes) + " are needed");
  return Bytes(text.begin(), text.end());
}

}  // namespace cagemark
