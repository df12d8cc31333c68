#pragma once
// The output's options.
#include <cmath>
#include <string>

#include "options/options.hpp"

namespace impsph {

// Where and what a run writes.
struct OutputSettings {
  std::string out;  // the run's directory
  bool log_residuals = false;
  long vtk_every = 0;
  long checkpoint_every = 0;
  long keep_checkpoints = 3;  // the newest K checkpoints are kept (0: all)
  bool overwrite = false;     // replace another run's files in --out
  bool quiet = false;
  double progress_interval = 2.0;  // seconds between progress lines and file updates
};

inline const options::Table<OutputSettings>& output_options() {
  using S = OutputSettings;
  static const options::Table<S> rows = [] {
    options::Table<S> t;
    t.push_back(options::text("out", &S::out, "output directory").restartable());
    t.push_back(options::flag("log-residuals", &S::log_residuals, "write every iteration's residual to residuals.csv"));
    t.push_back(options::number("vtk-every", &S::vtk_every, "VTK snapshot every N steps (0: none)")
                    .require<long long>([](long long v) { return v >= 0; }, "be >= 0")
                    .restartable());
    t.push_back(options::number("checkpoint-every", &S::checkpoint_every, "checkpoint every N steps (0: none)")
                    .require<long long>([](long long v) { return v >= 0; }, "be >= 0")
                    .restartable());
    t.push_back(options::number("keep-checkpoints", &S::keep_checkpoints, "keep the newest K checkpoints (0: all)")
                    .require<long long>([](long long v) { return v >= 0; }, "be >= 0")
                    .when_given([](const S& s) {
                      return s.checkpoint_every > 0 ? std::string()
                                                    : "--keep-checkpoints applies to runs with --checkpoint-every N > "
                                                      "0, not one that writes no checkpoints";
                    })
                    .restartable());
    t.push_back(options::flag("overwrite", &S::overwrite,
                              "replace the files of another run in --out (otherwise such a directory is refused)")
                    .restartable());
    t.push_back(options::flag("quiet", &S::quiet, "no progress lines").restartable());
    t.push_back(options::number("progress-interval", &S::progress_interval,
                                "seconds between progress lines and file updates")
                    .require<double>([](double v) { return std::isfinite(v) && v >= 0; }, "be a finite number >= 0")
                    .restartable());
    return t;
  }();
  return rows;
}

}  // namespace impsph
