#pragma once
// The run's time stepping: the step size, the end, and how steps are controlled.
//
// --dt-control adaptive: a step whose fixed point does not meet the tolerances within
// --max-iters, or that leaves the mid-point rule's domain (explicit schemes: that ends with a
// state that is not physical), is rejected: the state is restored and the step retried with half
// the step, down to --dt-min; after --dt-grow-after accepted steps the step doubles again, never
// above the requested CFL. --dt-control fixed takes every step at the requested CFL and accepts
// what the solver ends with. --dt-goal cheapest: among the steps that converge, the one with the
// least work per simulated time (StepController).
#include <cmath>
#include <string>

#include "options/options.hpp"

namespace impsph {

enum class DtControl { fixed, adaptive };
enum class DtGoal { largest, cheapest };

struct RunControl {
  double cfl = 1.0;     // dt = cfl h / c0
  double t_end = 3.0;   // in the scene's time unit (length / c0)
  long step_limit = -1;  // --steps: stop after this many steps (-1: run to t_end)
  DtControl dt_control = DtControl::adaptive;
  double dt_min = -1;   // smallest step, in CFL units (-1: cfl / 64)
  int dt_grow_after = 4;
  DtGoal dt_goal = DtGoal::largest;

  double effective_dt_min() const { return dt_min < 0 ? cfl / 64 : dt_min; }
};

inline const options::Table<RunControl>& run_control_options() {
  using S = RunControl;
  static const options::Table<S> rows = [] {
    options::Table<S> t;
    const auto adaptive_only = [](const char* option) {
      return [option](const S& s) {
        return s.dt_control == DtControl::adaptive
                   ? std::string()
                   : std::string("--") + option + " applies to --dt-control adaptive, not --dt-control fixed";
      };
    };
    t.push_back(options::number("cfl", &S::cfl, "CFL number: dt = cfl h / c0 (adaptive: the largest step)")
                    .require<double>([](double v) { return std::isfinite(v) && v > 0; }, "be a finite number > 0"));
    t.push_back(options::number("t-end", &S::t_end, "end time in units of the scene's length / c0")
                    .require<double>([](double v) { return std::isfinite(v) && v > 0; }, "be a finite number > 0")
                    .restartable());
    t.push_back(options::number("steps", &S::step_limit, "stop after this many steps (-1: run to --t-end)")
                    .require<long long>([](long long v) { return v == -1 || v >= 1; }, "be >= 1")
                    .restartable());
    t.push_back(options::choice("dt-control", &S::dt_control,
                                {{"adaptive", DtControl::adaptive}, {"fixed", DtControl::fixed}},
                                "adaptive: reject a step that fails and retry it with dt/2; fixed: every step at --cfl"));
    t.push_back(options::number("dt-min", &S::dt_min, "adaptive: the smallest step, in CFL units (-1: cfl / 64)")
                    .check([](const S& s) { return s.dt_min == -1 || (std::isfinite(s.dt_min) && s.dt_min > 0); },
                           [](const S& s) { return "--dt-min must be > 0 (got " + options::format(s.dt_min) + ")"; })
                    .check([](const S& s) { return s.effective_dt_min() <= s.cfl; },
                           [](const S& s) {
                             return "--dt-min " + options::format(s.dt_min) + " is above the CFL " +
                                    options::format(s.cfl);
                           })
                    .when_given(adaptive_only("dt-min")));
    t.push_back(options::number("dt-grow-after", &S::dt_grow_after,
                                "adaptive: double the step after this many accepted steps")
                    .require<long long>([](long long v) { return v >= 1; }, "be >= 1")
                    .when_given(adaptive_only("dt-grow-after")));
    t.push_back(options::choice("dt-goal", &S::dt_goal, {{"largest", DtGoal::largest}, {"cheapest", DtGoal::cheapest}},
                                "adaptive: largest: the largest step that converges; cheapest: the step with the least "
                                "work (sweeps and preconditioner work) per simulated time")
                    .when_given(adaptive_only("dt-goal"))
                    .later_addition());
    return t;
  }();
  return rows;
}

}  // namespace impsph
