#include <iostream>

#include "cli.h"
#include "core/heap_policy.h"

int main(int argc, char** argv) {
  cagemark::apply_heap_policy();  // before any thread: see core/heap_policy.h
  std::vector<std::string> args(argv, argv + argc);
  return cagemark::run(args, std::cout, std::cerr);
}
