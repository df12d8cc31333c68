#pragma once
// Everything a run is configured with, independent of precision and dimension.
#include <limits>
#include <string>
#include <vector>

namespace impsph {

enum class Scheme { imp_geometric, imp_arithmetic, symplectic, heun, rk4 };
enum class MidPositions { mid, start };
enum class Relaxation { fixed, automatic };
enum class Solver { relax, anderson };
enum class Rebuild { automatic, always };

struct RunConfig {
  // Scene: the normal impact (METHOD.md section 3).
  std::string scene = "normal-impact";
  int dim = 2;
  int nx = 20;
  double hdx = 2.0;   // h / dx
  double mach = 0.1;  // U / c0
  double cfl = 1.0;   // dt = cfl h / c0
  double t_end = 3.0; // in units of 1 / c0
  long max_steps = -1;  // stop after this many steps (-1: run to t_end)

  // Integrator.
  Scheme scheme = Scheme::imp_geometric;
  MidPositions positions = MidPositions::mid;
  Solver solver = Solver::relax;
  Relaxation relax = Relaxation::fixed;
  double alpha = 0.0;    // relaxation factor (auto: its starting value f0)
  double mindec = 0.2;   // auto: f grows after an iteration whose residual fell by less than this factor
  double inc = 0.25;     // auto: f <- inc + (1 - inc) f
  double tol = 1e-8;     // on the 95th percentile of the per-particle residual
  double tol_max = -1;   // on the largest per-particle residual (-1: 100 tol)
  double tol_power = std::numeric_limits<double>::infinity();  // on the power residual (inf: off)
  int max_iters = 50;
  int anderson_depth = 10;
  double anderson_damping = 0.5;

  // Neighbour search.
  double skin = 0.25;  // in units of h
  int cells_per_radius = 1;
  Rebuild rebuild = Rebuild::automatic;

  // Numerics and machine.
  std::string precision = "double";
  int threads = 0;  // 0: OpenMP default

  // Output.
  std::string out;
  bool log_residuals = false;
  long vtk_every = 0;
  long checkpoint_every = 0;
  std::string restart;
  bool quiet = false;
  double progress_interval = 2.0;  // seconds between progress lines

  double effective_tol_max() const { return tol_max < 0 ? 100.0 * tol : tol_max; }
};

const char* to_string(Scheme s);
const char* to_string(MidPositions p);
const char* to_string(Relaxation r);
const char* to_string(Solver s);
const char* to_string(Rebuild r);
bool is_imp(Scheme s);

// Throws std::invalid_argument naming the offending value.
void validate(const RunConfig& c);

// Every field, by its command-line name (without dashes, '-' as '_'), for summary.json and
// checkpoints. from_json throws std::invalid_argument for a missing or ill-typed field.
std::string config_to_json(const RunConfig& c);
RunConfig config_from_json(const std::string& text);

// Options a restart may change; the rest is the checkpointed run's.
bool restart_may_change(const std::string& option);

}  // namespace impsph
