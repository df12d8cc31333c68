#pragma once
// Everything a run is configured with: each module's settings, gathered. The option rows come
// from the modules' tables (scene, model, integrator, solver, neighbours, output) plus the run's
// own (time step, end, machine); nothing here lists an option a second time.
#include <functional>
#include <string>
#include <vector>

#include "integrators/integrator.hpp"
#include "io/output.hpp"
#include "model/model.hpp"
#include "options/options.hpp"
#include "particles/neighbourhood.hpp"
#include "run/settings.hpp"
#include "scenes/scene.hpp"
#include "solvers/fixed_point.hpp"

namespace impsph {

struct MachineSettings {
  std::string precision = "double";
  int threads = 0;  // 0: OpenMP default
};

// Bounds on the work of a run.
struct LimitSettings {
  long max_steps = 10'000'000;  // a run whose settings imply more steps is refused
  double energy_bound = 0.1;     // |E - E0| / E0 above it: status "suspect"
};

struct RunConfig {
  SceneParams scene;
  ModelSettings model;
  RunControl time;
  IntegratorSettings integrator;
  SolverSettings solver;
  NeighbourSettings neighbours;
  MachineSettings machine;
  OutputSettings output;
  LimitSettings limits;
};

struct OptionGroup {
  std::string name, description;
  options::Table<RunConfig> rows;
};
// Every option, by group, in the order --help shows them.
const std::vector<OptionGroup>& option_groups();
const options::Table<RunConfig>& all_options();
// nullptr for an unknown name ("--cfl" or "cfl").
const options::Row<RunConfig>* find_option(const std::string& name);

// Every row's checks and the rules that combine options; throws std::invalid_argument naming
// the offending option. needs_out: the command's --out is required (a Python run may have none).
void validate(const RunConfig& c, bool needs_out = true);

// Refuses (std::invalid_argument) an option in given (as typed, "--alpha") that does not apply
// to the configured run, naming it and where it applies: the rows' own rules (when_given: a
// scene's option with another scene, a solver's with another solver, ...) and the run's (the
// solver group belongs to the IMP schemes). Options left at their defaults are never refused.
void check_applicable(const RunConfig& c, const std::vector<std::string>& given);

// The most --threads accepted (a multiple of the machine's cores) and the machine's cores.
int thread_cap();
int machine_cores();

// Every option by its JSON key, for summary.json and checkpoints; from_json throws
// std::invalid_argument for a missing or ill-typed key.
std::string config_to_json(const RunConfig& c);
RunConfig config_from_json(const std::string& text);

}  // namespace impsph
