#pragma once
// Shared helpers for the kernel tests: configurations and an independent brute-force reference
// of the operators (O(N^2), long double, formulas written from docs/method.md, not from the library).
#include <array>
#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "impsph/impsph.hpp"

namespace impsph::test {

template <class R, int D>
struct Config {
  using Real = R;
  static constexpr int dim = D;
};
using Configs = ::testing::Types<Config<float, 2>, Config<float, 3>, Config<double, 2>, Config<double, 3>>;

struct ConfigNames {
  template <class T>
  static std::string GetName(int) {
    return std::string(sizeof(typename T::Real) == 4 ? "float" : "double") + std::to_string(T::dim) + "d";
  }
};

// A lattice of n^Dim particles with spacing dx, optionally jittered, with random fields.
template <class Real, int Dim>
ParticleArrays<Real, Dim> make_particles(int n_side, double dx, double jitter, unsigned seed,
                                         std::size_t n_ghost_of_total = 0) {
  std::size_t n = 1;
  for (int d = 0; d < Dim; ++d) n *= std::size_t(n_side);
  ParticleArrays<Real, Dim> P(n - n_ghost_of_total, n_ghost_of_total);
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (std::size_t q = 0; q < n; ++q) {
    std::size_t rest = q;
    for (int d = 0; d < Dim; ++d) {
      const double i = double(rest % std::size_t(n_side));
      rest /= std::size_t(n_side);
      P.x[d][q] = Real((i + 0.5) * dx + jitter * dx * uni(gen));
      P.u[d][q] = Real(uni(gen));
    }
    P.p[q] = Real(uni(gen));
    P.rho[q] = Real(1.0 + 0.05 * uni(gen));
    P.m[q] = Real(std::pow(dx, Dim));
  }
  P.update_volumes();
  return P;
}

// F(r) with grad_i W_ij = F (r_i - r_j), Wendland C2, from the formula (support 2h).
inline long double wendland_grad_factor(long double r, long double h, int dim) {
  const long double pi = 3.141592653589793238462643383279502884L;
  const long double a = dim == 2 ? 7.0L / (4.0L * pi * h * h) : 21.0L / (16.0L * pi * h * h * h);
  const long double q = r / h;
  if (q >= 2.0L) return 0.0L;
  const long double t = 1.0L - q / 2.0L;
  return -(5.0L * a / (h * h)) * t * t * t;
}

template <int Dim>
struct Reference {
  std::vector<std::array<long double, Dim>> grad;
  std::vector<long double> div;
  std::vector<long double> grad_abs, div_abs;  // sum_j |term|: the scale of the rounding error
  std::size_t max_neighbours = 0;
};

// Brute force over all pairs, honouring ghosts (outputs for the owned ones only).
template <class Real, int Dim>
Reference<Dim> brute_force(const ParticleView<Real, Dim>& v, double h) {
  Reference<Dim> ref;
  ref.grad.assign(v.n_owned, {});
  ref.div.assign(v.n_owned, 0);
  ref.grad_abs.assign(v.n_owned, 0);
  ref.div_abs.assign(v.n_owned, 0);
  for (std::size_t i = 0; i < v.n_owned; ++i) {
    std::size_t nb = 0;
    for (std::size_t j = 0; j < v.n_total; ++j) {
      std::array<long double, Dim> dx;
      long double r2 = 0;
      for (int d = 0; d < Dim; ++d) {
        dx[d] = (long double)v.x[d][i] - (long double)v.x[d][j];
        r2 += dx[d] * dx[d];
      }
      const long double F = wendland_grad_factor(std::sqrt(r2), h, Dim);
      if (F == 0.0L) continue;
      ++nb;
      const long double Vj = v.vol[j];
      long double du_dx = 0, du_dx_abs = 0;
      for (int d = 0; d < Dim; ++d) {
        const long double t = Vj * ((long double)v.p[i] + v.p[j]) * F * dx[d];
        ref.grad[i][d] += t;
        ref.grad_abs[i] += std::fabs(t);
        du_dx += ((long double)v.u[d][j] - v.u[d][i]) * dx[d];
        du_dx_abs += std::fabs(((long double)v.u[d][j] - v.u[d][i]) * dx[d]);
      }
      ref.div[i] += Vj * F * du_dx;
      ref.div_abs[i] += std::fabs(Vj * F) * du_dx_abs;
    }
    ref.max_neighbours = std::max(ref.max_neighbours, nb);
  }
  return ref;
}

// Rounding-error bound for a sum of n terms each formed with a few roundings: gamma_k, k = n + c.
template <class Real>
long double gamma_bound(std::size_t n_terms, int extra_roundings) {
  const long double u = std::numeric_limits<Real>::epsilon() / 2;
  const long double k = (long double)(n_terms + std::size_t(extra_roundings));
  return k * u / (1 - k * u);
}

template <class Real, int Dim>
CellList<Real, Dim> sorted_cells(ParticleArrays<Real, Dim>& P, Real radius, int k = 1, Real skin = 0) {
  CellListOptions<Real, Dim> o;
  o.radius = radius;
  o.skin = skin;
  o.cells_per_radius = k;
  CellList<Real, Dim> cl(o);
  auto v = P.view();
  cl.sort(v);
  return cl;
}

}  // namespace impsph::test
