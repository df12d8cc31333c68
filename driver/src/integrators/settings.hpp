#pragma once
// The integrators' options: the scheme and the IMP's convergence criteria.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "options/options.hpp"

namespace impsph {

enum class MidPositions { mid, start };

struct IntegratorSettings {
  std::string scheme = "imp-geometric";
  MidPositions positions = MidPositions::mid;
  double tol = 1e-8;     // on the 95th percentile of the per-particle residual
  double tol_max = -1;   // on the largest per-particle residual (-1: 100 tol)
  double tol_power = std::numeric_limits<double>::infinity();  // on the power residual (inf: off)
  int max_iters = 50;
  bool allow_unconverged = false;  // a fixed iteration count is meant: unconverged steps are no fault

  double effective_tol_max() const { return tol_max < 0 ? 100.0 * tol : tol_max; }
};

std::vector<std::string> scheme_names();
// False for an unknown name too.
bool is_implicit(const std::string& scheme);
// "imp-geometric, imp-arithmetic"
std::string implicit_scheme_names();

inline const options::Table<IntegratorSettings>& integrator_options() {
  using S = IntegratorSettings;
  static const options::Table<S> rows = [] {
    options::Table<S> t;
    t.push_back(options::choice("scheme", &S::scheme, options::same_names(scheme_names()), "time integrator"));
    // The rest are the IMP's: refused, when given, with an explicit scheme.
    const auto imp_only = [](const char* option) {
      return [option](const S& s) {
        return is_implicit(s.scheme) ? std::string()
                                     : std::string("--") + option + " applies to the IMP schemes (" +
                                           implicit_scheme_names() + "), not --scheme " + s.scheme;
      };
    };
    t.push_back(options::choice("positions", &S::positions, {{"mid", MidPositions::mid}, {"start", MidPositions::start}},
                                "IMP: positions at the mid point or held at the step start")
                    .when_given(imp_only("positions")));
    t.push_back(options::number("tol", &S::tol, "tolerance on the 95th percentile of the per-particle residual")
                    .require<double>([](double v) { return std::isfinite(v) && v > 0; }, "be a finite number > 0")
                    .when_given(imp_only("tol")));
    t.push_back(options::number("tol-max", &S::tol_max, "tolerance on the largest per-particle residual (-1: 100 tol)")
                    .require<double>([](double v) { return v == -1 || v > 0; }, "be > 0")
                    .when_given(imp_only("tol-max")));
    t.push_back(options::number("tol-power", &S::tol_power, "tolerance on the power residual (inf: off)")
                    .require<double>([](double v) { return v > 0; }, "be > 0 or inf")
                    .when_given(imp_only("tol-power")));
    t.push_back(options::number("max-iters", &S::max_iters, "fixed-point iterations per step at most")
                    .require<long long>([](long long v) { return v >= 1 && v <= 10000000; }, "be in [1, 1e7]")
                    .when_given(imp_only("max-iters")));
    t.push_back(options::flag("allow-unconverged", &S::allow_unconverged,
                              "IMP: steps that end unconverged at --max-iters are what was asked (a fixed iteration "
                              "count, as the paper's runs); without it they make the run's status \"suspect\"")
                    .when_given(imp_only("allow-unconverged"))
                    .restartable()
                    .later_addition());
    return t;
  }();
  return rows;
}

}  // namespace impsph
