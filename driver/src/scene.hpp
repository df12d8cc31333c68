#pragma once
// The normal impact (METHOD.md section 3; AQUAgpusph examples/2D/normal_impact): two patches of
// a square (cube) of fluid hitting each other head on, no boundaries, no gravity, no viscosity.
#include <cmath>

#include "config.hpp"
#include "eos.hpp"
#include "physics.hpp"
#include "state.hpp"

namespace impsph {

template <class Real, int Dim>
struct Scene {
  State<Real, Dim> state;
  LinearEos<Real> eos;
  Terms terms;
  double h = 0, dx = 0, dt = 0, c0 = 0, t_end = 0;  // t_end in time units (the CLI's is t c0)
};

template <class Real, int Dim>
Scene<Real, Dim> normal_impact(const RunConfig& c) {
  Scene<Real, Dim> sc;
  const double rho0 = 1.0, U = 1.0;
  sc.dx = 1.0 / c.nx;
  sc.h = c.hdx * sc.dx;
  sc.c0 = U / c.mach;
  sc.dt = c.cfl * sc.h / sc.c0;
  sc.t_end = c.t_end / sc.c0;
  sc.eos = {Real(sc.c0), Real(rho0)};
  sc.terms = Terms{};  // pressure only
  std::size_t n = 1;
  for (int d = 0; d < Dim; ++d) n *= std::size_t(c.nx);
  auto& s = sc.state;
  s.resize(n);
  const double mass = rho0 * std::pow(sc.dx, Dim);
  for (std::size_t q = 0; q < n; ++q) {
    std::size_t rest = q;
    std::size_t last = 0;
    for (int d = 0; d < Dim; ++d) {
      const std::size_t i = rest % std::size_t(c.nx);
      rest /= std::size_t(c.nx);
      s.x[d][q] = Real(-0.5 + (double(i) + 0.5) * sc.dx);
      last = i;
    }
    // Patches split along the last axis: the lower half moves up, the upper half down.
    s.u[Dim - 1][q] = Real(last < std::size_t(c.nx / 2) ? U : -U);
    s.rho[q] = Real(rho0);
    s.m[q] = Real(mass);
  }
  return sc;
}

}  // namespace impsph
