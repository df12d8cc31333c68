// impsph command line: impsph run normal-impact [options] --out DIR | impsph run --restart FILE
#include <cstdio>
#include <iostream>
#include <new>
#include <string>
#include <stdexcept>

#include "app/cli.hpp"
#include "app/exit_codes.hpp"
#include "app/simulation.hpp"
#include "impsph/operators.hpp"

int main(int argc, char** argv) {
  using namespace impsph;
  const Command cmd = parse_command_line(argc, argv, std::cout, std::cerr);
  try {
    switch (cmd.kind) {
      case Command::Kind::done: return cmd.exit_code;
      case Command::Kind::info: {
        std::printf("impsph 0.1.0\nsimd arch: %s (available:", simd_arch().c_str());
        for (const auto& a : available_simd_archs()) std::printf(" %s", a.c_str());
        std::printf(")\n");
        return exit_code::ok;
      }
      case Command::Kind::run: return run_simulation(cmd.config, cmd.given);
      case Command::Kind::restart: return restart_simulation(cmd.checkpoint, cmd.config, cmd.given);
    }
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "impsph: %s\n", e.what());
    return exit_code::bad_input;
  } catch (const std::bad_alloc& e) {
    // OutOfMemory names what needed the memory; a plain std::bad_alloc does not.
    const std::string what = e.what();
    std::fprintf(stderr, "impsph: %s\n", what == "std::bad_alloc" ? "out of memory" : what.c_str());
    return exit_code::failure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "impsph: %s\n", e.what());
    return exit_code::failure;
  }
  return exit_code::failure;
}
