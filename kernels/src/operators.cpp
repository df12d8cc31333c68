#include "impsph/operators.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>

#include "impsph/evaluators.hpp"
#include "impsph/pair_loop.hpp"
#include "impsph/sweep.hpp"
#include "sweep_instances.hpp"

IMPSPH_OPERATOR_SWEEPS(IMPSPH_SWEEP_DECLARE)

namespace impsph {

namespace {

struct ArchInfo {
  SimdArchId arch;
  const char* name;
};

#define IMPSPH_ARCH_INFO_(ID, NAME, ...) {SimdArchId::ID, NAME},
constexpr ArchInfo arch_table[] = {IMPSPH_EACH_SIMD_ARCH(IMPSPH_ARCH_INFO_, _)};
#undef IMPSPH_ARCH_INFO_

bool cpu_supports(SimdArchId a) {
  [[maybe_unused]] const auto cpu = xsimd::available_architectures();
  switch (a) {
#define IMPSPH_ARCH_TEST_(ID, NAME, TYPE, TEST, ...) \
  case SimdArchId::ID: return TEST;
    IMPSPH_EACH_SIMD_ARCH(IMPSPH_ARCH_TEST_, _)
#undef IMPSPH_ARCH_TEST_
  }
  return false;
}

SimdArchId best_arch() {
  for (const auto& a : arch_table)
    if (cpu_supports(a.arch)) return a.arch;
  return arch_table[std::size(arch_table) - 1].arch;
}

SimdArchId arch_by_name(const std::string& name) {
  if (name == "best") return best_arch();
  for (const auto& a : arch_table) {
    if (name != a.name) continue;
    if (!cpu_supports(a.arch))
      throw std::invalid_argument("SIMD arch '" + name + "' is not supported by this CPU");
    return a.arch;
  }
  std::string known;
  for (const auto& a : arch_table) known += std::string(known.empty() ? "" : ", ") + a.name;
  throw std::invalid_argument("unknown SIMD arch '" + name + "' (known: best, " + known + ")");
}

SimdArchId initial_arch() {
  const char* env = std::getenv("IMPSPH_SIMD");
  return env && *env ? arch_by_name(env) : best_arch();
}

std::atomic<SimdArchId>& current_arch() {
  static std::atomic<SimdArchId> arch{initial_arch()};
  return arch;
}

template <class Real, int Dim, class Kernel>
PositionArrays<Real, Dim> checked_inputs(const char* op, const CellList<Real, Dim>& cells,
                                            const Kernel& kernel,
                                            const ParticleView<Real, Dim>& in, bool need_p, bool need_u,
                                            const RateView<Real, Dim>& out, bool need_grad, bool need_div,
                                            InputCheck check) {
  auto fail = [&](const std::string& why) { throw std::invalid_argument(std::string(op) + ": " + why); };
  if (in.n_total != cells.n_total() || in.n_owned != cells.n_owned())
    fail("the view has " + std::to_string(in.n_owned) + " owned / " + std::to_string(in.n_total) +
         " total particles but the cell list was sorted with " + std::to_string(cells.n_owned()) + " / " +
         std::to_string(cells.n_total()));
  if (kernel.support > cells.options().radius)
    fail("kernel support " + std::to_string(kernel.support) + " exceeds the cell list radius " +
         std::to_string(cells.options().radius) + " (neighbours would be missed)");
  if (in.n_total == 0) return {};
  PositionArrays<Real, Dim> x;
  for (int d = 0; d < Dim; ++d) {
    if (!in.x[d]) fail("position component " + std::to_string(d) + " is null");
    if (need_u && !in.u[d]) fail("velocity component " + std::to_string(d) + " is null");
    if (need_grad && !out.grad[d] && in.n_owned) fail("gradient output component " + std::to_string(d) + " is null");
    x[d] = in.x[d];
  }
  if (!in.vol) fail("volume field is null (set vol = m / rho)");
  if (need_p && !in.p) fail("pressure field is null");
  if (need_div && !out.div && in.n_owned) fail("divergence output is null");
  if (check == InputCheck::structure) return x;
  // Non-finite input would come out as silent garbage: find it (one cheap pass) and name it.
  // Block by block, one field at a time, without branches (the loops vectorise); a block with a
  // bad value is searched again for the last one.
  const std::size_t n = in.n_total;
  constexpr std::size_t block = 1024;
  const long long nblocks = (long long)((n + block - 1) / block);
  const auto ok_at = [&](std::size_t i) {
    bool ok = std::isfinite(in.vol[i]) && in.vol[i] > Real(0);
    if (need_p) ok = ok && std::isfinite(in.p[i]);
    for (int d = 0; d < Dim; ++d) {
      ok = ok && std::isfinite(in.x[d][i]);
      if (need_u) ok = ok && std::isfinite(in.u[d][i]);
    }
    return ok;
  };
  const auto all_finite = [](const Real* f, std::size_t i0, std::size_t i1) {
    int ok = 1;
    for (std::size_t i = i0; i < i1; ++i) ok &= int(std::fabs(f[i]) <= std::numeric_limits<Real>::max());
    return ok != 0;
  };
  long long bad = -1;
#pragma omp parallel for schedule(static) reduction(max : bad)
  for (long long b = 0; b < nblocks; ++b) {
    const std::size_t i0 = std::size_t(b) * block, i1 = std::min(n, i0 + block);
    int positive = 1;
    for (std::size_t i = i0; i < i1; ++i) positive &= int(in.vol[i] > Real(0));
    bool ok = positive && all_finite(in.vol, i0, i1) && (!need_p || all_finite(in.p, i0, i1));
    for (int d = 0; d < Dim; ++d) ok = ok && all_finite(in.x[d], i0, i1) && (!need_u || all_finite(in.u[d], i0, i1));
    if (ok) continue;
    for (std::size_t i = i1; i-- > i0;)
      if (!ok_at(i)) {
        bad = std::max(bad, (long long)i);
        break;
      }
  }
  if (bad >= 0) {
    const std::size_t i = std::size_t(bad);
    if (std::isfinite(in.vol[i]) && !(in.vol[i] > Real(0)))
      fail("particle " + std::to_string(i) + " has a volume <= 0 (" + std::to_string(double(in.vol[i])) +
           "; it must be > 0)");
    std::string what = !std::isfinite(in.vol[i])            ? "volume"
                       : need_p && !std::isfinite(in.p[i]) ? "pressure"
                                                           : "position or velocity";
    fail("particle " + std::to_string(i) + " has a non-finite " + what);
  }
  // Moved too far since the last sort: pairs beyond the candidates would be missed silently.
  const Real limit = Real(0.5) * cells.list_skin();
  const std::size_t moved = cells.first_displaced(x, limit);
  if (moved < in.n_total) {
    const bool whole = cells.list_skin() == cells.options().skin;
    fail("particle " + std::to_string(moved) + " moved more than " + (whole ? "skin/2" : "list_skin/2") + " = " +
         std::to_string(limit) + " since the cell list was sorted (" +
         (whole ? "sort again when CellList::still_valid() is false" : "widen the lists when CellList::lists_valid() is false") +
         ")");
  }
  return x;
}

template <class Real, int Dim>
std::array<const Real*, Dim> const_ptrs(const std::array<Real*, Dim>& a) {
  std::array<const Real*, Dim> c;
  for (int d = 0; d < Dim; ++d) c[d] = a[d];
  return c;
}

}  // namespace

template <class Real, int Dim, class Path, class Kernel>
void gradient(Path path, const CellList<Real, Dim>& cells, const Kernel& kernel,
              const ParticleView<Real, Dim>& in, const RateView<Real, Dim>& out, InputCheck check) {
  const auto x = checked_inputs("gradient", cells, kernel, in, true, false, out, true, false, check);
  if (in.n_owned == 0) return;
  sweep(path, cells, kernel, x, GradientEvaluator<Real, Dim>{in.vol, in.p, out.grad});
}

template <class Real, int Dim, class Path, class Kernel>
void divergence(Path path, const CellList<Real, Dim>& cells, const Kernel& kernel,
                const ParticleView<Real, Dim>& in, const RateView<Real, Dim>& out, InputCheck check) {
  const auto x = checked_inputs("divergence", cells, kernel, in, false, true, out, false, true, check);
  if (in.n_owned == 0) return;
  sweep(path, cells, kernel, x, DivergenceEvaluator<Real, Dim>{in.vol, const_ptrs<Real, Dim>(in.u), out.div});
}

template <class Real, int Dim, class Path, class Kernel>
void grad_div(Path path, const CellList<Real, Dim>& cells, const Kernel& kernel,
              const ParticleView<Real, Dim>& in, const RateView<Real, Dim>& out, InputCheck check) {
  const auto x = checked_inputs("grad_div", cells, kernel, in, true, true, out, true, true, check);
  if (in.n_owned == 0) return;
  sweep(path, cells, kernel, x,
      GradDivEvaluator<Real, Dim>{in.vol, in.p, const_ptrs<Real, Dim>(in.u), out.grad, out.div});
}

SimdArchId simd_arch_id() { return current_arch().load(); }

std::string simd_arch() {
  const SimdArchId a = current_arch().load();
  for (const auto& info : arch_table)
    if (info.arch == a) return info.name;
  return "unknown";
}

std::vector<std::string> available_simd_archs() {
  std::vector<std::string> names;
  for (const auto& a : arch_table)
    if (cpu_supports(a.arch)) names.emplace_back(a.name);
  return names;
}

void set_simd_arch(const std::string& name) { current_arch().store(arch_by_name(name)); }

template <class Real>
std::size_t simd_width() {
  // The register width: xsimd's batch types exist only for the archs this file is compiled for.
  return with_simd_arch([](auto arch) -> std::size_t { return decltype(arch)::alignment() / sizeof(Real); });
}

#define IMPSPH_OPERATORS(REAL, DIM, PATH)                                                          \
  template void gradient(PATH, const CellList<REAL, DIM>&, const SphKernel<REAL, DIM>&,          \
                         const ParticleView<REAL, DIM>&, const RateView<REAL, DIM>&, InputCheck);  \
  template void divergence(PATH, const CellList<REAL, DIM>&, const SphKernel<REAL, DIM>&,        \
                           const ParticleView<REAL, DIM>&, const RateView<REAL, DIM>&, InputCheck); \
  template void grad_div(PATH, const CellList<REAL, DIM>&, const SphKernel<REAL, DIM>&,          \
                         const ParticleView<REAL, DIM>&, const RateView<REAL, DIM>&, InputCheck);

#define IMPSPH_OPERATORS_PATHS(REAL, DIM) \
  IMPSPH_OPERATORS(REAL, DIM, ScalarPath) \
  IMPSPH_OPERATORS(REAL, DIM, SimdPath)

IMPSPH_OPERATORS_PATHS(float, 2)
IMPSPH_OPERATORS_PATHS(float, 3)
IMPSPH_OPERATORS_PATHS(double, 2)
IMPSPH_OPERATORS_PATHS(double, 3)

template std::size_t simd_width<float>();
template std::size_t simd_width<double>();

}  // namespace impsph
