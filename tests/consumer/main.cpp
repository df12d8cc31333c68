// Wraps its own arrays in a view, sorts, runs the fused operators, checks skew-adjointness.
#include <cmath>
#include <cstdio>
#include <vector>

#include <impsph/impsph.hpp>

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
  return std::fabs(s) <= 1e-12 * scale && scale > 0 ? 0 : 1;
}
