// impsph command line: impsph run normal-impact [options] --out DIR
#include <cstdio>
#include <map>
#include <new>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>

#include "config.hpp"
#include "impsph/operators.hpp"
#include "simulation.hpp"

namespace {

template <class E>
CLI::Option* add_choice(CLI::App& app, const std::string& name, E& target, const std::map<std::string, E>& choices,
                        const std::string& help) {
  std::string names;
  for (const auto& [k, v] : choices) names += (names.empty() ? "" : "|") + k;
  return app.add_option(name, target, help + " (" + names + ")")
      ->transform(CLI::CheckedTransformer(choices))
      ->type_name("{" + names + "}");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace impsph;
  CLI::App app{"impsph: energy-consistent implicit mid-point WCSPH"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "impsph 0.1.0");

  RunConfig c;
  CLI::App* run = app.add_subcommand("run", "run a scene");
  run->add_option("scene", c.scene, "scene to run (normal-impact)")->check(CLI::IsMember({"normal-impact"}));
  run->add_option("--out", c.out, "output directory")->required();

  auto* scene = run->add_option_group("scene", "normal impact parameters");
  scene->add_option("--dim", c.dim, "2 or 3")->check(CLI::IsMember({2, 3}));
  scene->add_option("--nx", c.nx, "particles across the square (even)")->check(CLI::Range(2, 1 << 20));
  scene->add_option("--hdx", c.hdx, "smoothing length over particle spacing");
  scene->add_option("--mach", c.mach, "Mach number U / c0");
  scene->add_option("--cfl", c.cfl, "CFL number: dt = cfl h / c0");
  scene->add_option("--t-end", c.t_end, "end time in units of 1/c0");
  scene->add_option("--steps", c.max_steps, "stop after this many steps");

  auto* integ = run->add_option_group("integrator", "time integration");
  add_choice(*integ, "--scheme", c.scheme,
             {{"imp-geometric", Scheme::imp_geometric},
              {"imp-arithmetic", Scheme::imp_arithmetic},
              {"symplectic", Scheme::symplectic},
              {"heun", Scheme::heun},
              {"rk4", Scheme::rk4}},
             "time integrator");
  add_choice(*integ, "--positions", c.positions, {{"mid", MidPositions::mid}, {"start", MidPositions::start}},
             "IMP: positions at the mid point or held at the step start");
  add_choice(*integ, "--solver", c.solver, {{"relax", Solver::relax}, {"anderson", Solver::anderson}},
             "IMP fixed-point solver");
  add_choice(*integ, "--relax", c.relax, {{"fixed", Relaxation::fixed}, {"auto", Relaxation::automatic}},
             "relaxation rule");
  integ->add_option("--alpha", c.alpha, "relaxation factor (auto: its starting value)");
  integ->add_option("--mindec", c.mindec, "auto relaxation: minimum residual decrease factor");
  integ->add_option("--inc", c.inc, "auto relaxation: f <- inc + (1 - inc) f");
  integ->add_option("--tol", c.tol, "tolerance on the 95th percentile of the per-particle residual");
  integ->add_option("--tol-max", c.tol_max, "tolerance on the largest per-particle residual (default 100 tol)");
  integ->add_option("--tol-power", c.tol_power, "tolerance on the power residual (default inf: off)");
  integ->add_option("--max-iters", c.max_iters, "fixed-point iterations per step at most");
  integ->add_option("--anderson-depth", c.anderson_depth, "Anderson: differences kept (m)");
  integ->add_option("--anderson-damping", c.anderson_damping, "Anderson: damping beta in (0, 1]");

  auto* nb = run->add_option_group("neighbours", "neighbour search");
  nb->add_option("--skin", c.skin, "search skin in units of h");
  nb->add_option("--cells-per-radius", c.cells_per_radius, "cell subdivision k (cell edge = radius / k)");
  add_choice(*nb, "--rebuild", c.rebuild, {{"auto", Rebuild::automatic}, {"always", Rebuild::always}},
             "re-sort only when particles moved beyond the skin, or before every sweep");

  auto* mach = run->add_option_group("machine", "numerics and machine");
  mach->add_option("--precision", c.precision, "float or double")->check(CLI::IsMember({"float", "double"}));
  mach->add_option("--threads", c.threads, "OpenMP threads (0: default)");

  auto* outg = run->add_option_group("output", "output");
  outg->add_flag("--log-residuals", c.log_residuals, "write every iteration's residual to residuals.csv");
  outg->add_option("--vtk-every", c.vtk_every, "VTK snapshot every N steps (0: none)");
  outg->add_flag("--quiet", c.quiet, "no progress lines");
  outg->add_option("--progress-interval", c.progress_interval, "seconds between progress lines and file updates");

  CLI::App* info = app.add_subcommand("info", "print build and machine information");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : exit_code::bad_input;
  }
  try {
    if (info->parsed()) {
      std::printf("impsph 0.1.0\nsimd arch: %s (available:", simd_arch().c_str());
      for (const auto& a : available_simd_archs()) std::printf(" %s", a.c_str());
      std::printf(")\n");
      return exit_code::ok;
    }
    return run_simulation(c);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "impsph: %s\n", e.what());
    return exit_code::bad_input;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "impsph: out of memory\n");
    return exit_code::failure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "impsph: %s\n", e.what());
    return exit_code::failure;
  }
}
