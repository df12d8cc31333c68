#pragma once
// The fixed-point solvers' options. A solver with a parameter of its own adds its member and its
// row here.
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "options/options.hpp"

namespace impsph {

enum class Relaxation { fixed, automatic, geometric };

struct SolverSettings {
  std::string solver = "anderson";
  Relaxation relax = Relaxation::fixed;
  double alpha = 0.0;   // relaxation factor (auto: its starting value f0)
  double mindec = 0.2;  // auto: f grows after an iteration whose residual fell by less than this factor
  double inc = 0.25;    // auto: f <- inc + (1 - inc) f
  double alpha_ratio = 1.0;  // geometric: 1 - f <- ratio (1 - f) after every iteration
  int anderson_depth = 20;
  double anderson_damping = 0.7;
  int krylov_dim = 30;  // Newton-Krylov: GMRES restart length
  std::string preconditioner = "none";
};

std::vector<std::string> solver_names();
std::vector<std::string> preconditioner_names();  // "none" and the registry's (preconditioners/preconditioner.hpp)

inline const options::Table<SolverSettings>& solver_options() {
  using S = SolverSettings;
  static const options::Table<S> rows = [] {
    options::Table<S> t;
    t.push_back(options::choice("solver", &S::solver, options::same_names(solver_names()), "IMP fixed-point solver"));
    // A solver's own options: refused, when given, with another solver. (That the whole group
    // applies to the IMP schemes only is the run's rule: app/run_config.cpp.)
    const auto only_with = [](const char* option, std::function<bool(const S&)> ok, const char* where) {
      return [=](const S& s) {
        if (ok(s)) return std::string();
        std::string now = "--solver " + s.solver;
        if (s.solver == "relax")
          now += s.relax == Relaxation::automatic   ? " --relax auto"
                 : s.relax == Relaxation::geometric ? " --relax geometric"
                                                    : " --relax fixed";
        return std::string("--") + option + " applies to the IMP schemes with " + where + ", not " + now;
      };
    };
    const auto relax = [](const S& s) { return s.solver == "relax"; };
    const auto relax_auto = [](const S& s) { return s.solver == "relax" && s.relax == Relaxation::automatic; };
    const auto relax_geometric = [](const S& s) { return s.solver == "relax" && s.relax == Relaxation::geometric; };
    const auto anderson = [](const S& s) { return s.solver == "anderson"; };
    const auto newton = [](const S& s) { return s.solver == "newton"; };
    t.push_back(options::choice("relax", &S::relax,
                                {{"fixed", Relaxation::fixed},
                                 {"auto", Relaxation::automatic},
                                 {"geometric", Relaxation::geometric}},
                                "relaxation rule")
                    .when_given(only_with("relax", relax, "--solver relax")));
    t.push_back(options::number("alpha", &S::alpha, "relaxation factor (auto: its starting value)")
                    .require<double>([](double v) { return v >= 0 && v < 1; }, "be in [0, 1)")
                    .when_given(only_with("alpha", relax, "--solver relax")));
    t.push_back(options::number("mindec", &S::mindec, "auto relaxation: minimum residual decrease factor")
                    .require<double>([](double v) { return std::isfinite(v) && v > 0; }, "be a finite number > 0")
                    .when_given(only_with("mindec", relax_auto, "--solver relax --relax auto")));
    t.push_back(options::number("inc", &S::inc, "auto relaxation: f <- inc + (1 - inc) f")
                    .require<double>([](double v) { return v > 0 && v <= 1; }, "be in (0, 1]")
                    .when_given(only_with("inc", relax_auto, "--solver relax --relax auto")));
    t.push_back(options::number("alpha-ratio", &S::alpha_ratio,
                                "geometric relaxation: 1 - f <- ratio (1 - f) after every iteration")
                    .require<double>([](double v) { return v > 0 && v <= 1; }, "be in (0, 1]")
                    .when_given(only_with("alpha-ratio", relax_geometric, "--solver relax --relax geometric"))
                    .later_addition());
    t.push_back(options::number("anderson-depth", &S::anderson_depth, "Anderson: differences kept (m)")
                    .require<long long>([](long long v) { return v >= 1 && v <= 100; }, "be in [1, 100]")
                    .when_given(only_with("anderson-depth", anderson, "--solver anderson")));
    t.push_back(options::number("anderson-damping", &S::anderson_damping, "Anderson: damping beta in (0, 1]")
                    .require<double>([](double v) { return v > 0 && v <= 1; }, "be in (0, 1]")
                    .when_given(only_with("anderson-damping", anderson, "--solver anderson")));
    t.push_back(options::number("krylov-dim", &S::krylov_dim, "Newton-Krylov: GMRES restart length")
                    .require<long long>([](long long v) { return v >= 1 && v <= 200; }, "be in [1, 200]")
                    .when_given(only_with("krylov-dim", newton, "--solver newton")));
    const auto krylov = [](const S& s) { return s.solver == "anderson" || s.solver == "newton"; };
    t.push_back(options::choice("preconditioner", &S::preconditioner, options::same_names(preconditioner_names()),
                                "IMP: preconditioner of the fixed-point equations (docs/solver.md)")
                    .when_given(only_with("preconditioner", krylov, "--solver anderson or newton"))
                    .later_addition());
    return t;
  }();
  return rows;
}

}  // namespace impsph
