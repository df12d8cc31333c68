#include "app/run_config.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <omp.h>

namespace impsph {

namespace {

options::Table<MachineSettings> machine_options() {
  using S = MachineSettings;
  options::Table<S> t;
  t.push_back(options::choice("precision", &S::precision, options::same_names({"float", "double"}),
                              "floating-point precision"));
  t.push_back(options::number("threads", &S::threads, "OpenMP threads (0: default)")
                  .require<long long>([](long long v) { return v >= 0 && v <= 4096; }, "be in [0, 4096]")
                  .restartable());
  return t;
}

options::Table<LimitSettings> limit_options() {
  using S = LimitSettings;
  options::Table<S> t;
  t.push_back(options::number("max-steps", &S::max_steps,
                              "refuse a run whose settings imply more steps than this (and stop an adaptive run there)")
                  .require<long long>([](long long v) { return v >= 1 && v <= 1'000'000'000'000'000LL; },
                                      "be in [1, 1e15]")
                  .restartable());
  t.push_back(options::number("energy-bound", &S::energy_bound,
                              "status ok needs the state energy within this fraction of E0 at the end (inf: no bound)")
                  .require<double>([](double v) { return v > 0; }, "be > 0 or inf")
                  .restartable()
                  .later_addition());
  return t;
}

}  // namespace

const std::vector<OptionGroup>& option_groups() {
  static const std::vector<OptionGroup> groups = [] {
    using R = RunConfig;
    std::vector<OptionGroup> g;
    g.push_back({"scene", "the scene", options::bind(scene_options(), &R::scene)});
    g.push_back({"time", "time step and end", options::bind(run_control_options(), &R::time)});
    g.push_back({"model", "the physical model", options::bind(model_options(), &R::model)});
    g.push_back({"integrator", "time integration", options::bind(integrator_options(), &R::integrator)});
    g.push_back({"solver", "the IMP's fixed-point solver", options::bind(solver_options(), &R::solver)});
    g.push_back({"neighbours", "neighbour search", options::bind(neighbour_options(), &R::neighbours)});
    g.push_back({"machine", "numerics and machine", options::bind(machine_options(), &R::machine)});
    auto output = options::bind(output_options(), &R::output);
    for (auto& r : output)
      if (r.name == "log-residuals")  // the IMP's iterations: an explicit scheme has none to log
        r.when_given([](const R& c) {
          return is_implicit(c.integrator.scheme) ? std::string()
                                                  : "--log-residuals applies to the IMP schemes (" +
                                                        implicit_scheme_names() + "), not --scheme " +
                                                        c.integrator.scheme;
        });
    g.push_back({"output", "output", std::move(output)});
    g.push_back({"limits", "bounds on a run's work", options::bind(limit_options(), &R::limits)});
    return g;
  }();
  return groups;
}

const options::Table<RunConfig>& all_options() {
  static const options::Table<RunConfig> rows = [] {
    options::Table<RunConfig> t;
    for (const auto& g : option_groups()) t.insert(t.end(), g.rows.begin(), g.rows.end());
    return t;
  }();
  return rows;
}

const options::Row<RunConfig>* find_option(const std::string& name) {
  for (const auto& r : all_options())
    if (r.flag() == name || r.name == name) return &r;
  return nullptr;
}

int machine_cores() { return std::max(1, omp_get_num_procs()); }
int thread_cap() { return std::max(64, 4 * machine_cores()); }

void check_applicable(const RunConfig& c, const std::vector<std::string>& given) {
  for (const auto& g : option_groups())
    for (const auto& r : g.rows) {
      if (std::find(given.begin(), given.end(), r.flag()) == given.end()) continue;
      // The fixed-point solver's options, --solver included, are the IMP's.
      if (g.name == "solver" && !is_implicit(c.integrator.scheme))
        throw std::invalid_argument(fmt::format("{} applies to the IMP schemes ({}), not --scheme {}", r.flag(),
                                                implicit_scheme_names(), c.integrator.scheme));
      options::validate_given(r, c);
    }
}

namespace {

// Settings the working precision cannot resolve: a flow whose density perturbation is a few
// rounding units of rho0 (its pressure c0^2 (rho - rho0) is then rounding noise), and a tolerance
// below which the squared residuals the solvers sum underflow, so that "converged" means nothing.
template <class Real>
void check_resolvable(const RunConfig& c, const Scene& sc) {
  const char* precision = sizeof(Real) == 4 ? "float" : "double";
  // 100 rounding units: the perturbation resolved to 1 %; below, the state energy wanders by
  // tens of per cent (measured: --mach 1e-8 in double on taylor-green).
  const double resolution = 100 * double(std::numeric_limits<Real>::epsilon());
  if (sc.perturbation > 0 && sc.perturbation < resolution) {
    const int k = sc.perturbation_mach_power;
    const std::string fix =
        k > 0 ? fmt::format("--mach at least {:.3g}", c.scene.mach * std::pow(resolution / sc.perturbation, 1.0 / k))
              : fmt::format("a scene amplitude of at least {:.3g}", resolution);
    throw std::invalid_argument(fmt::format(
        "{} gives density perturbations of {:.3g} rho0, below what {} resolves ({:.3g} rho0: 100 rounding units); "
        "needs {}{}",
        k > 0 ? "--mach " + options::format(c.scene.mach) : "--amplitude " + options::format(c.scene.amplitude),
        sc.perturbation, precision, resolution, fix, sizeof(Real) == 4 ? ", or --precision double" : ""));
  }
  if (!is_implicit(c.integrator.scheme)) return;
  const double tol_floor = std::sqrt(double(std::numeric_limits<Real>::min()));
  const auto check_tol = [&](const char* option, double tol) {
    if (tol < tol_floor)
      throw std::invalid_argument(fmt::format(
          "{} {:.3g} is below {:.3g}, where the squared residuals the solvers sum underflow in {}: no step can be "
          "told converged; use at least that (a residual near {:.0e} is the rounding floor in {})",
          option, tol, tol_floor, precision, std::numeric_limits<Real>::epsilon(), precision));
  };
  check_tol("--tol", c.integrator.tol);
  check_tol("--tol-max", c.integrator.effective_tol_max());
}

}  // namespace

void validate(const RunConfig& c, bool needs_out) {
  options::validate(all_options(), c);
  const Scene sc = make_scene(c.scene);  // the scene checks the parameters it cannot set up
  if (c.machine.precision == "float")
    check_resolvable<float>(c, sc);
  else
    check_resolvable<double>(c, sc);
  if (needs_out && c.output.out.empty()) throw std::invalid_argument("--out DIR is required");
  if (c.machine.threads > thread_cap())
    throw std::invalid_argument(fmt::format("--threads {} is far more than the {} cores of this machine (at most {})",
                                            c.machine.threads, machine_cores(), thread_cap()));
  if (!is_implicit(c.integrator.scheme) && c.solver.solver != SolverSettings{}.solver)
    throw std::invalid_argument(fmt::format("--solver applies to the IMP schemes, not {}", c.integrator.scheme));
}

std::string config_to_json(const RunConfig& c) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& r : all_options()) j[r.key()] = options::to_json(r.get(c));
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

RunConfig config_from_json(const std::string& text) {
  RunConfig c;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("run configuration: ") + e.what());
  }
  if (!j.is_object()) throw std::invalid_argument("run configuration: not a JSON object");
  for (const auto& r : all_options()) {
    const auto it = j.find(r.key());
    if (it == j.end()) {
      if (r.added_later) continue;  // an older checkpoint: the option's default
      throw std::invalid_argument("run configuration: '" + r.key() + "' is missing");
    }
    const options::Value v = options::from_json(r.key(), r.kind, *it);
    if (r.kind == options::Kind::choice) {
      const auto& s = std::get<std::string>(v);
      if (std::find(r.choices.begin(), r.choices.end(), s) == r.choices.end())
        throw std::invalid_argument("run configuration: '" + r.key() + "' has the unknown value '" + s + "'");
    }
    if (r.kind == options::Kind::integer) {
      const long long x = std::get<long long>(v);
      if (x < r.min_integer || x > r.max_integer)
        throw std::invalid_argument("run configuration: '" + r.key() + "' is out of range");
    }
    r.set(c, v);
  }
  return c;
}

}  // namespace impsph
