#include "app/run_config.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace impsph {

namespace {

options::Table<RunControl> run_control_options() {
  using S = RunControl;
  options::Table<S> t;
  t.push_back(options::number("cfl", &S::cfl, "CFL number: dt = cfl h / c0")
                  .require<double>([](double v) { return std::isfinite(v) && v > 0; }, "be a finite number > 0"));
  t.push_back(options::number("t-end", &S::t_end, "end time in units of the scene's length / c0")
                  .require<double>([](double v) { return std::isfinite(v) && v > 0; }, "be a finite number > 0")
                  .restartable());
  t.push_back(options::number("steps", &S::max_steps, "stop after this many steps (-1: run to --t-end)")
                  .require<long long>([](long long v) { return v == -1 || v >= 1; }, "be >= 1")
                  .restartable());
  return t;
}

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

}  // namespace

const std::vector<OptionGroup>& option_groups() {
  static const std::vector<OptionGroup> groups = [] {
    using R = RunConfig;
    std::vector<OptionGroup> g;
    g.push_back({"scene", "the scene", options::bind(scene_options(), &R::scene)});
    g.push_back({"time", "time step and end", options::bind(run_control_options(), &R::run)});
    g.push_back({"model", "the physical model", options::bind(model_options(), &R::model)});
    g.push_back({"integrator", "time integration", options::bind(integrator_options(), &R::integrator)});
    g.push_back({"solver", "the IMP's fixed-point solver", options::bind(solver_options(), &R::solver)});
    g.push_back({"neighbours", "neighbour search", options::bind(neighbour_options(), &R::neighbours)});
    g.push_back({"machine", "numerics and machine", options::bind(machine_options(), &R::machine)});
    g.push_back({"output", "output", options::bind(output_options(), &R::output)});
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

void validate(const RunConfig& c) {
  options::validate(all_options(), c);
  make_scene(c.scene);  // the scene checks the parameters it cannot set up
  if (c.output.out.empty()) throw std::invalid_argument("--out DIR is required");
  if (!is_implicit(c.integrator.scheme) && c.solver.solver != "relax")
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
    if (it == j.end()) throw std::invalid_argument("run configuration: '" + r.key() + "' is missing");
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
