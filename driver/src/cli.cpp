#include "cli.hpp"

#include <map>
#include <ostream>

#include <CLI/CLI.hpp>

#include "simulation.hpp"

namespace impsph {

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

Command parse_command_line(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  Command cmd;
  RunConfig& c = cmd.config;
  CLI::App app{"impsph: energy-consistent implicit mid-point WCSPH"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "impsph 0.1.0");
  std::vector<CLI::Option*> options;
  auto keep = [&](CLI::Option* o) {
    options.push_back(o);
    return o;
  };

  CLI::App* run = app.add_subcommand("run", "run a scene, or continue one from a checkpoint");
  auto* scene_opt = run->add_option("scene", c.scene, "scene to run (normal-impact)")->check(CLI::IsMember({"normal-impact"}));
  keep(run->add_option("--out", c.out, "output directory"));
  auto* restart_opt = run->add_option("--restart", cmd.checkpoint, "continue the run saved in this checkpoint");

  auto* scene = run->add_option_group("scene", "normal impact parameters");
  keep(scene->add_option("--dim", c.dim, "2 or 3")->check(CLI::IsMember({2, 3})));
  keep(scene->add_option("--nx", c.nx, "particles across the square (even)")->check(CLI::Range(2, 1 << 20)));
  keep(scene->add_option("--hdx", c.hdx, "smoothing length over particle spacing"));
  keep(scene->add_option("--mach", c.mach, "Mach number U / c0"));
  keep(scene->add_option("--cfl", c.cfl, "CFL number: dt = cfl h / c0"));
  keep(scene->add_option("--t-end", c.t_end, "end time in units of 1/c0"));
  keep(scene->add_option("--steps", c.max_steps, "stop after this many steps"));

  auto* integ = run->add_option_group("integrator", "time integration");
  keep(add_choice(*integ, "--scheme", c.scheme,
                  {{"imp-geometric", Scheme::imp_geometric},
                   {"imp-arithmetic", Scheme::imp_arithmetic},
                   {"symplectic", Scheme::symplectic},
                   {"heun", Scheme::heun},
                   {"rk4", Scheme::rk4}},
                  "time integrator"));
  keep(add_choice(*integ, "--positions", c.positions, {{"mid", MidPositions::mid}, {"start", MidPositions::start}},
                  "IMP: positions at the mid point or held at the step start"));
  keep(add_choice(*integ, "--solver", c.solver, {{"relax", Solver::relax}, {"anderson", Solver::anderson}},
                  "IMP fixed-point solver"));
  keep(add_choice(*integ, "--relax", c.relax, {{"fixed", Relaxation::fixed}, {"auto", Relaxation::automatic}},
                  "relaxation rule"));
  keep(integ->add_option("--alpha", c.alpha, "relaxation factor (auto: its starting value)"));
  keep(integ->add_option("--mindec", c.mindec, "auto relaxation: minimum residual decrease factor"));
  keep(integ->add_option("--inc", c.inc, "auto relaxation: f <- inc + (1 - inc) f"));
  keep(integ->add_option("--tol", c.tol, "tolerance on the 95th percentile of the per-particle residual"));
  keep(integ->add_option("--tol-max", c.tol_max, "tolerance on the largest per-particle residual (default 100 tol)"));
  keep(integ->add_option("--tol-power", c.tol_power, "tolerance on the power residual (default inf: off)"));
  keep(integ->add_option("--max-iters", c.max_iters, "fixed-point iterations per step at most"));
  keep(integ->add_option("--anderson-depth", c.anderson_depth, "Anderson: differences kept (m)"));
  keep(integ->add_option("--anderson-damping", c.anderson_damping, "Anderson: damping beta in (0, 1]"));

  auto* nb = run->add_option_group("neighbours", "neighbour search");
  keep(nb->add_option("--skin", c.skin, "search skin in units of h"));
  keep(nb->add_option("--cells-per-radius", c.cells_per_radius, "cell subdivision k (cell edge = radius / k)"));
  keep(add_choice(*nb, "--rebuild", c.rebuild, {{"auto", Rebuild::automatic}, {"always", Rebuild::always}},
                  "re-sort only when particles moved beyond the skin, or before every sweep"));

  auto* mach = run->add_option_group("machine", "numerics and machine");
  keep(mach->add_option("--precision", c.precision, "float or double")->check(CLI::IsMember({"float", "double"})));
  keep(mach->add_option("--threads", c.threads, "OpenMP threads (0: default)"));

  auto* outg = run->add_option_group("output", "output");
  keep(outg->add_flag("--log-residuals", c.log_residuals, "write every iteration's residual to residuals.csv"));
  keep(outg->add_option("--vtk-every", c.vtk_every, "VTK snapshot every N steps (0: none)"));
  keep(outg->add_option("--checkpoint-every", c.checkpoint_every, "checkpoint every N steps (0: none)"));
  keep(outg->add_flag("--quiet", c.quiet, "no progress lines"));
  keep(outg->add_option("--progress-interval", c.progress_interval,
                        "seconds between progress lines and file updates"));

  CLI::App* info = app.add_subcommand("info", "print build and machine information");

  try {
    // CLI11 2.1 loops forever on an empty positional argument and reads an empty option value as
    // 0; an empty argument is never meaningful here, so it is refused before CLI11 sees it.
    for (int i = 1; i < argc; ++i)
      if (argv[i][0] == '\0')
        throw CLI::ValidationError("argument " + std::to_string(i), "is empty");
    app.parse(argc, argv);
    if (info->parsed()) {
      cmd.kind = Command::Kind::info;
      return cmd;
    }
    for (auto* o : options)
      if (o->count() > 0) cmd.given.push_back(o->get_name());
    if (restart_opt->count() > 0) {
      if (scene_opt->count() > 0) throw CLI::ValidationError("--restart", "takes the scene from the checkpoint; give no scene");
      cmd.kind = Command::Kind::restart;
      return cmd;
    }
    if (scene_opt->count() == 0) throw CLI::RequiredError("scene (or --restart FILE)");
    if (c.out.empty()) throw CLI::RequiredError("--out");
    cmd.kind = Command::Kind::run;
  } catch (const CLI::ParseError& e) {
    cmd.kind = Command::Kind::done;
    const int rc = app.exit(e, out, err);
    cmd.exit_code = rc == 0 ? 0 : exit_code::bad_input;
  }
  return cmd;
}

}  // namespace impsph
