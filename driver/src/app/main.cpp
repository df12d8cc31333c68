// impsph command line: impsph run normal-impact [options] --out DIR | impsph run --restart FILE
//
// Under mpirun every rank runs this: the options, the checks and the errors are the same on every
// rank (an error found on some ranks only is raised on all, parallel/collective.hpp), so rank 0
// alone prints, and every rank exits with the same status.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <new>
#include <string>
#include <stdexcept>

#include "app/cli.hpp"
#include "app/exit_codes.hpp"
#include "app/simulation.hpp"
#include "errors.hpp"
#include "impsph/operators.hpp"
#include "parallel/communicator.hpp"

namespace {

int run_command(int argc, char** argv) {
  using namespace impsph;
  const Communicator& comm = world();
  std::ostream muted(nullptr);  // the other ranks' copies of the command line's messages
  const Command cmd = parse_command_line(argc, argv, comm.root() ? std::cout : muted, comm.root() ? std::cerr : muted);
  const auto report = [&](const std::string& what) {
    if (comm.root()) std::fprintf(stderr, "impsph: %s\n", what.c_str());
  };
  try {
    switch (cmd.kind) {
      case Command::Kind::done: return cmd.exit_code;
      case Command::Kind::info: {
        if (!comm.root()) return exit_code::ok;
        std::printf("impsph %s\nsimd arch: %s (available:", IMPSPH_VERSION, simd_arch().c_str());
        for (const auto& a : available_simd_archs()) std::printf(" %s", a.c_str());
        std::printf(")\n");
        const std::string mpi = mpi_library();
        std::printf("mpi: %s\nranks: %d\n", mpi.empty() ? "none (built without MPI)" : mpi.c_str(), comm.size());
        return exit_code::ok;
      }
      case Command::Kind::run: return run_simulation(cmd.config, cmd.given);
      case Command::Kind::restart: return restart_simulation(cmd.checkpoint, cmd.config, cmd.given);
    }
  } catch (const std::invalid_argument& e) {
    report(e.what());
    return exit_code::bad_input;
  } catch (const std::exception& e) {
    report(failure_text(e));
    return exit_code::failure;
  }
  return exit_code::failure;
}

}  // namespace

int main(int argc, char** argv) {
  impsph::start_parallel(argc, argv);
  int code = run_command(argc, argv);
  // What went to the standard output (info, --help, --version) must have arrived: a full disk
  // or a closed pipe is a failure, not exit 0.
  if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
    const int e = errno;
    std::fprintf(stderr, "impsph: cannot write the standard output: %s\n", std::strerror(e ? e : EIO));
    if (code == impsph::exit_code::ok) code = impsph::exit_code::failure;
  }
  impsph::end_parallel();
  return code;
}
