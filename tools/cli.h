#pragma once
/// \file cli.h
/// The `cagemark` command line: `main` forwards to run(), so tests drive it in-process.
#include <ostream>
#include <string>
#include <vector>

namespace cagemark {

/// Runs one command line (args[0] is the program name). Returns the process exit code
/// (core/error.h ExitCode: 0 ok/detected, 1 not detected, 2 usage, 3 input, 4 record,
/// 5 capacity, 6 output, 7 internal).
int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace cagemark
