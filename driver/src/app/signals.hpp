#pragma once
// The command line's stop requests: SIGINT, SIGTERM, SIGHUP, SIGPIPE, SIGQUIT (Ctrl-\) and a batch
// system's limits, SIGXCPU (CPU time) and SIGXFSZ (file size), ask the run to stop, where the
// default action would kill it with its status still "running". With SIGXFSZ handled, the write
// past the limit fails (EFBIG) instead: the run ends "failed".
#include <csignal>
#include <cstddef>
#include <iterator>
#include <string>

namespace impsph {

// Whether a stop signal arrived since the handlers were installed.
bool stop_requested();
// " by SIGXCPU (the CPU time limit)", or "" when no signal reached this process (distributed:
// another rank's).
std::string stopped_by();

// Installs the handlers for its life (and clears the request); the previous ones come back after.
class SignalHandlers {
 public:
  SignalHandlers();
  ~SignalHandlers();
  SignalHandlers(const SignalHandlers&) = delete;
  SignalHandlers& operator=(const SignalHandlers&) = delete;

 private:
  static constexpr int signals[] = {SIGINT, SIGTERM, SIGHUP, SIGPIPE, SIGQUIT, SIGXCPU, SIGXFSZ};
  struct sigaction old_[std::size(signals)] {};
};

}  // namespace impsph
