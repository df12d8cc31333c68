#pragma once
// A whole run of the command line: the assembly, its files, progress, divergence, interrupts.
#include <string>
#include <vector>

#include "app/run_config.hpp"

namespace impsph {

// Runs the configured simulation and returns the process exit code. Messages go to stderr.
// given lists the options the user set explicitly (an option that does not apply to the run is
// refused only when given). Bad input throws std::invalid_argument.
int run_simulation(const RunConfig& config, const std::vector<std::string>& given = {});

// Continues the run saved in a checkpoint. given lists the options the user set explicitly;
// only those whose row may change on a restart are taken from overrides (others:
// std::invalid_argument). A corrupt, truncated or foreign checkpoint throws CheckpointError (an
// std::invalid_argument).
int restart_simulation(const std::string& checkpoint, const RunConfig& overrides,
                       const std::vector<std::string>& given);

}  // namespace impsph
