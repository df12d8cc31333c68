#include "config.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace impsph {

const char* to_string(Scheme s) {
  switch (s) {
    case Scheme::imp_geometric: return "imp-geometric";
    case Scheme::imp_arithmetic: return "imp-arithmetic";
    case Scheme::symplectic: return "symplectic";
    case Scheme::heun: return "heun";
    case Scheme::rk4: return "rk4";
  }
  return "?";
}
const char* to_string(MidPositions p) { return p == MidPositions::mid ? "mid" : "start"; }
const char* to_string(Relaxation r) { return r == Relaxation::fixed ? "fixed" : "auto"; }
const char* to_string(Solver s) { return s == Solver::relax ? "relax" : "anderson"; }
const char* to_string(Rebuild r) { return r == Rebuild::automatic ? "auto" : "always"; }
bool is_imp(Scheme s) { return s == Scheme::imp_geometric || s == Scheme::imp_arithmetic; }

namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

void finite(double v, const char* name) {
  require(std::isfinite(v), fmt::format("{} must be a finite number (got {})", name, v));
}

}  // namespace

void validate(const RunConfig& c) {
  require(c.scene == "normal-impact", fmt::format("unknown scene '{}' (known: normal-impact)", c.scene));
  require(c.dim == 2 || c.dim == 3, fmt::format("--dim must be 2 or 3 (got {})", c.dim));
  require(c.nx >= 2 && c.nx % 2 == 0, fmt::format("--nx must be even and >= 2 (got {})", c.nx));
  const double particles = std::pow(double(c.nx), c.dim);
  require(particles < 2e9, fmt::format("--nx {} in {}D gives {:.3g} particles, more than impsph indexes (2e9)",
                                       c.nx, c.dim, particles));
  for (auto [v, n] : {std::pair{c.hdx, "--hdx"}, {c.mach, "--mach"}, {c.cfl, "--cfl"}, {c.t_end, "--t-end"},
                      {c.alpha, "--alpha"}, {c.mindec, "--mindec"}, {c.inc, "--inc"}, {c.tol, "--tol"},
                      {c.skin, "--skin"}, {c.anderson_damping, "--anderson-damping"},
                      {c.progress_interval, "--progress-interval"}})
    finite(v, n);
  require(c.hdx > 0, fmt::format("--hdx must be > 0 (got {})", c.hdx));
  require(c.hdx <= 16, fmt::format("--hdx {} is unreasonably large (at most 16)", c.hdx));
  require(c.mach > 0 && c.mach < 1, fmt::format("--mach must be in (0, 1) (got {})", c.mach));
  require(c.cfl > 0, fmt::format("--cfl must be > 0 (got {})", c.cfl));
  require(c.t_end > 0, fmt::format("--t-end must be > 0 (got {})", c.t_end));
  require(c.max_steps == -1 || c.max_steps >= 1, fmt::format("--steps must be >= 1 (got {})", c.max_steps));
  require(c.alpha >= 0 && c.alpha < 1, fmt::format("--alpha must be in [0, 1) (got {})", c.alpha));
  require(c.mindec > 0, fmt::format("--mindec must be > 0 (got {})", c.mindec));
  require(c.inc > 0 && c.inc <= 1, fmt::format("--inc must be in (0, 1] (got {})", c.inc));
  require(c.tol > 0, fmt::format("--tol must be > 0 (got {})", c.tol));
  require(c.tol_max == -1 || c.tol_max > 0, fmt::format("--tol-max must be > 0 (got {})", c.tol_max));
  require(!(c.tol_power <= 0) && !std::isnan(c.tol_power),
          fmt::format("--tol-power must be > 0 or inf (got {})", c.tol_power));
  require(c.max_iters >= 1 && c.max_iters <= 10000000,
          fmt::format("--max-iters must be in [1, 1e7] (got {})", c.max_iters));
  require(c.anderson_depth >= 1 && c.anderson_depth <= 100,
          fmt::format("--anderson-depth must be in [1, 100] (got {})", c.anderson_depth));
  require(c.anderson_damping > 0 && c.anderson_damping <= 1,
          fmt::format("--anderson-damping must be in (0, 1] (got {})", c.anderson_damping));
  require(c.skin >= 0 && c.skin <= 8, fmt::format("--skin must be in [0, 8] (units of h, got {})", c.skin));
  require(c.cells_per_radius >= 1 && c.cells_per_radius <= 4,
          fmt::format("--cells-per-radius must be in [1, 4] (got {})", c.cells_per_radius));
  require(c.precision == "float" || c.precision == "double",
          fmt::format("--precision must be float or double (got '{}')", c.precision));
  require(c.threads >= 0 && c.threads <= 4096, fmt::format("--threads must be in [0, 4096] (got {})", c.threads));
  require(c.vtk_every >= 0, fmt::format("--vtk-every must be >= 0 (got {})", c.vtk_every));
  require(c.checkpoint_every >= 0, fmt::format("--checkpoint-every must be >= 0 (got {})", c.checkpoint_every));
  require(c.progress_interval >= 0, fmt::format("--progress-interval must be >= 0 (got {})", c.progress_interval));
  require(!c.out.empty(), "--out DIR is required");
  if (!is_imp(c.scheme)) {
    require(c.solver == Solver::relax, fmt::format("--solver applies to the IMP schemes, not {}", to_string(c.scheme)));
  }
}

namespace {

template <class E>
E enum_from(const std::string& name, std::initializer_list<E> all) {
  for (E e : all)
    if (name == to_string(e)) return e;
  throw std::invalid_argument("unknown value '" + name + "'");
}

}  // namespace

std::string config_to_json(const RunConfig& c) {
  nlohmann::json j = {{"scene", c.scene},
                      {"dim", c.dim},
                      {"nx", c.nx},
                      {"hdx", c.hdx},
                      {"mach", c.mach},
                      {"cfl", c.cfl},
                      {"t_end", c.t_end},
                      {"steps", c.max_steps},
                      {"scheme", to_string(c.scheme)},
                      {"positions", to_string(c.positions)},
                      {"solver", to_string(c.solver)},
                      {"relax", to_string(c.relax)},
                      {"alpha", c.alpha},
                      {"mindec", c.mindec},
                      {"inc", c.inc},
                      {"tol", c.tol},
                      {"tol_max", c.tol_max},
                      {"tol_power", std::isfinite(c.tol_power) ? nlohmann::json(c.tol_power) : nlohmann::json("inf")},
                      {"max_iters", c.max_iters},
                      {"anderson_depth", c.anderson_depth},
                      {"anderson_damping", c.anderson_damping},
                      {"skin", c.skin},
                      {"cells_per_radius", c.cells_per_radius},
                      {"rebuild", to_string(c.rebuild)},
                      {"precision", c.precision},
                      {"threads", c.threads},
                      {"out", c.out},
                      {"log_residuals", c.log_residuals},
                      {"vtk_every", c.vtk_every},
                      {"checkpoint_every", c.checkpoint_every},
                      {"quiet", c.quiet},
                      {"progress_interval", c.progress_interval}};
  return j.dump();
}

RunConfig config_from_json(const std::string& text) {
  try {
    const auto j = nlohmann::json::parse(text);
    RunConfig c;
    c.scene = j.at("scene").get<std::string>();
    c.dim = j.at("dim").get<int>();
    c.nx = j.at("nx").get<int>();
    c.hdx = j.at("hdx").get<double>();
    c.mach = j.at("mach").get<double>();
    c.cfl = j.at("cfl").get<double>();
    c.t_end = j.at("t_end").get<double>();
    c.max_steps = j.at("steps").get<long>();
    c.scheme = enum_from(j.at("scheme").get<std::string>(), {Scheme::imp_geometric, Scheme::imp_arithmetic,
                                                              Scheme::symplectic, Scheme::heun, Scheme::rk4});
    c.positions = enum_from(j.at("positions").get<std::string>(), {MidPositions::mid, MidPositions::start});
    c.solver = enum_from(j.at("solver").get<std::string>(), {Solver::relax, Solver::anderson});
    c.relax = enum_from(j.at("relax").get<std::string>(), {Relaxation::fixed, Relaxation::automatic});
    c.alpha = j.at("alpha").get<double>();
    c.mindec = j.at("mindec").get<double>();
    c.inc = j.at("inc").get<double>();
    c.tol = j.at("tol").get<double>();
    c.tol_max = j.at("tol_max").get<double>();
    c.tol_power = j.at("tol_power").is_string() ? std::numeric_limits<double>::infinity()
                                                : j.at("tol_power").get<double>();
    c.max_iters = j.at("max_iters").get<int>();
    c.anderson_depth = j.at("anderson_depth").get<int>();
    c.anderson_damping = j.at("anderson_damping").get<double>();
    c.skin = j.at("skin").get<double>();
    c.cells_per_radius = j.at("cells_per_radius").get<int>();
    c.rebuild = enum_from(j.at("rebuild").get<std::string>(), {Rebuild::automatic, Rebuild::always});
    c.precision = j.at("precision").get<std::string>();
    c.threads = j.at("threads").get<int>();
    c.out = j.at("out").get<std::string>();
    c.log_residuals = j.at("log_residuals").get<bool>();
    c.vtk_every = j.at("vtk_every").get<long>();
    c.checkpoint_every = j.at("checkpoint_every").get<long>();
    c.quiet = j.at("quiet").get<bool>();
    c.progress_interval = j.at("progress_interval").get<double>();
    return c;
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("run configuration: ") + e.what());
  }
}

bool restart_may_change(const std::string& option) {
  for (const char* ok : {"--out", "--t-end", "--steps", "--threads", "--quiet", "--progress-interval",
                         "--checkpoint-every", "--vtk-every"})
    if (option == ok) return true;
  return false;
}

}  // namespace impsph
