#pragma once
// A whole run: scene, integrator, energy bookkeeping, output files, progress, divergence.
#include <string>
#include <vector>

#include "config.hpp"

namespace impsph {

namespace exit_code {
inline constexpr int ok = 0;
inline constexpr int failure = 1;      // I/O and other runtime errors
inline constexpr int bad_input = 2;    // invalid options or values
inline constexpr int diverged = 3;     // non-finite values or density <= 0
inline constexpr int interrupted = 130;
}  // namespace exit_code

// Runs the configured simulation and returns the process exit code. Messages go to stderr.
int run_simulation(const RunConfig& config);

// Continues the run saved in a checkpoint. given lists the options the user set explicitly; only
// those restart_may_change() accepts are taken from overrides (others: std::invalid_argument).
// A corrupt, truncated or foreign checkpoint throws CheckpointError (an std::invalid_argument).
int restart_simulation(const std::string& checkpoint, const RunConfig& overrides,
                       const std::vector<std::string>& given);

}  // namespace impsph
