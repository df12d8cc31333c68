#pragma once
// A run stepped by its host (the Python module's Simulation): the command line's run, with its
// files when it has an output directory, without the loop that runs it to the end.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "app/run_config.hpp"

namespace impsph {

// What one step() did.
enum class Advance {
  stepped,      // one accepted step
  ended,        // the run ended without a step (diverged, --max-steps): status() and message() say why
  interrupted,  // a stop was asked for: the step rolled back (or, asked after it, kept); see why
};

// A particle field's own storage (Real: float or double), in the particles' present order.
struct FieldRef {
  std::string name;
  void* data;
  std::size_t n;
  bool state;  // carried: the state the next step, the energy ledger and checkpoints rely on
};

class SteppedRun {
 public:
  virtual ~SteppedRun() = default;
  // Asked after every fixed-point iteration and after every step.
  virtual void set_stop_check(std::function<bool()> stop) = 0;
  // One accepted step (see Advance). A failure of the run's files throws, with the run ended.
  virtual Advance step(std::string* why) = 0;
  // At the configured end (--t-end, --steps).
  virtual bool finished() const = 0;
  // Moves the end to t_end (t c0); std::invalid_argument as --t-end's checks.
  virtual void set_t_end(double t_end) = 0;
  virtual double time() const = 0;  // t c0
  virtual long steps() const = 0;
  virtual const RunConfig& config() const = 0;
  virtual std::string status() const = 0;
  virtual std::string message() const = 0;
  // The content of a table (energy.csv, solver.csv, residuals.csv, error.csv) so far.
  virtual std::string table(const std::string& file) const = 0;
  virtual std::string summary_json() const = 0;
  // Writes a checkpoint (with an output directory: its tables flushed first, as the command's).
  virtual void checkpoint(const std::string& path) = 0;
  // Writes the buffered rows of the tables (no fsync).
  virtual void flush() = 0;
  // Ends the run: "ok" (or "suspect") at its end, else "interrupted"; the files completed and the
  // final summary written. Idempotent.
  virtual void close() = 0;
  virtual bool closed() const = 0;
  virtual int dim() const = 0;
  virtual bool single_precision() const = 0;
  virtual std::vector<FieldRef> fields() = 0;
  virtual const std::vector<std::uint32_t>& ids() const = 0;
  // The EOS's pressure of every particle into out (n values of the working precision).
  virtual void pressures(void* out) const = 0;
};

// A run of config (no output directory when config.output.out is empty: then --vtk-every and
// --checkpoint-every are refused). given: the options set explicitly, as "--cfl". Bad input
// throws std::invalid_argument with the command line's message.
std::unique_ptr<SteppedRun> open_run(const RunConfig& config, const std::vector<std::string>& given);
// The continuation of a checkpoint; overrides and given as for restart_simulation. Without
// "--out" in given the run writes no files.
std::unique_ptr<SteppedRun> open_restart(const std::string& checkpoint, const RunConfig& overrides,
                                         const std::vector<std::string>& given);

}  // namespace impsph
