// Wraps its own arrays in a view, sorts, runs the fused operators, checks skew-adjointness; then
// runs its own evaluator (density.hpp) through the dispatched SIMD sweep on every arch this CPU
// has and compares it with the scalar path and with a brute-force sum.
#include <cmath>
#include <cstdio>
#include <vector>

#include <impsph/impsph.hpp>

#include "density.hpp"

int main() {
  const int n = 20;
  const double dx = 1.0 / n;
  std::vector<double> x, y, u, v, vol, p;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      x.push_back((i + 0.5) * dx);
      y.push_back((j + 0.5) * dx);
      u.push_back(std::sin(7.0 * i + j));
      v.push_back(std::cos(3.0 * i - j));
      p.push_back(std::sin(1.0 * i * j));
      vol.push_back(dx * dx);
    }
  impsph::ParticleView<double, 2> view;
  view.n_owned = view.n_total = x.size();
  view.x = {x.data(), y.data()};
  view.u = {u.data(), v.data()};
  view.vol = vol.data();
  view.p = p.data();
  const impsph::WendlandC2<double, 2> W(2 * dx);
  impsph::CellListOptions<double, 2> opt;
  opt.radius = W.support;
  impsph::CellList<double, 2> cells(opt);
  cells.sort(view);
  std::vector<double> gx(x.size()), gy(x.size()), div(x.size());
  impsph::RateView<double, 2> out;
  out.grad = {gx.data(), gy.data()};
  out.div = div.data();
  impsph::grad_div(impsph::SimdPath{}, cells, W, view, out);
  double s = 0, scale = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    s += vol[i] * (u[i] * gx[i] + v[i] * gy[i] + p[i] * div[i]);
    scale += vol[i] * std::fabs(u[i] * gx[i] + v[i] * gy[i]);
  }
  std::printf("impsph consumer: arch %s, skew-adjoint residual %.3e of %.3e\n", impsph::simd_arch().c_str(), s, scale);
  if (!(std::fabs(s) <= 1e-12 * scale && scale > 0)) return 1;

  // Own kernel and evaluator: density summation, m = 1.5 dx^2 (sorted with the view above).
  std::vector<double> m(x.size(), 1.5 * dx * dx), rho_scalar(x.size()), rho(x.size());
  const DensityKernel K(2 * dx);
  const impsph::PositionArrays<double, 2> pos{x.data(), y.data()};
  impsph::sweep(impsph::ScalarPath{}, cells, K, pos, DensityEvaluator{m.data(), rho_scalar.data()});
  int failures = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    double brute = 0;
    for (std::size_t j = 0; j < x.size(); ++j) {
      const double r2 = (x[i] - x[j]) * (x[i] - x[j]) + (y[i] - y[j]) * (y[i] - y[j]);
      if (r2 < K.support2()) brute += m[j] * K.w.value(r2);
    }
    if (!(std::fabs(rho_scalar[i] - brute) <= 1e-13 * brute)) ++failures;
  }
  for (const auto& arch : impsph::available_simd_archs()) {
    impsph::set_simd_arch(arch);
    impsph::sweep(impsph::SimdPath{}, cells, K, pos, DensityEvaluator{m.data(), rho.data()});
    double worst = 0;
    for (std::size_t i = 0; i < x.size(); ++i) worst = std::fmax(worst, std::fabs(rho[i] - rho_scalar[i]) / rho_scalar[i]);
    std::printf("impsph consumer: own density evaluator on %s: max relative difference to scalar %.2e\n", arch.c_str(),
                worst);
    if (!(worst <= 1e-13)) ++failures;
  }
  impsph::set_simd_arch("best");
  return failures == 0 && rho_scalar[x.size() / 2] > 1.0 ? 0 : 1;
}
