#pragma once
// The command line, parsed into what to do. Separate from main() so tests can feed it anything.
#include <iosfwd>
#include <string>
#include <vector>

#include "app/run_config.hpp"

namespace impsph {

struct Command {
  enum class Kind { run, restart, info, done } kind = Kind::done;
  int exit_code = 0;               // for done: help (0) or a parse error (2)
  RunConfig config;                // the options as given (restart: the overrides)
  std::string checkpoint;          // restart: the file
  std::vector<std::string> given;  // the options set explicitly, e.g. "--cfl"
};

// Never throws for bad input: errors are printed to err and give Kind::done with exit code 2.
Command parse_command_line(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace impsph
