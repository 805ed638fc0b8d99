// In-process runner of the cagemark CLI for the tests: run(args, out, err) with "cagemark" as
// argv[0], returning the exit code and both streams.
#pragma once
#include <sstream>
#include <string>
#include <vector>

#include "cli.h"

namespace cagemark::test {

struct Result {
  int code;
  std::string out, err;
};

inline Result cli(std::vector<std::string> args) {
  args.insert(args.begin(), "cagemark");
  std::ostringstream out, err;
  const int code = run(args, out, err);
  return {code, out.str(), err.str()};
}

}  // namespace cagemark::test
