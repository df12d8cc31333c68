#include "app/signals.hpp"

#include <atomic>

namespace impsph {

namespace {

std::atomic<bool> requested{false};
std::atomic<int> last_signal{0};  // the last one received, for the message
extern "C" void on_signal(int s) {
  last_signal = s;
  requested = true;
}

}  // namespace

bool stop_requested() { return requested; }

std::string stopped_by() {
  switch (last_signal.load()) {
    case SIGINT: return " by SIGINT";
    case SIGTERM: return " by SIGTERM";
    case SIGHUP: return " by SIGHUP";
    case SIGPIPE: return " by SIGPIPE";
    case SIGQUIT: return " by SIGQUIT";
    case SIGXCPU: return " by SIGXCPU (the CPU time limit)";
    case SIGXFSZ: return " by SIGXFSZ (the file size limit)";
    default: return "";
  }
}

SignalHandlers::SignalHandlers() {
  requested = false;
  last_signal = 0;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  for (std::size_t k = 0; k < std::size(signals); ++k) sigaction(signals[k], &sa, &old_[k]);
}

SignalHandlers::~SignalHandlers() {
  for (std::size_t k = 0; k < std::size(signals); ++k) sigaction(signals[k], &old_[k], nullptr);
}

}  // namespace impsph
