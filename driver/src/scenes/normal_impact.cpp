// The normal impact ("How to train your IMP"; AQUAgpusph examples/2D/normal_impact): two halves
// of the square [-0.5, 0.5]^2 (the cube in 3D) moving head on at U = 1, rho0 = 1, c0 = U / Ma;
// no boundaries, no gravity, no viscosity. Particle (i, j) sits at -0.5 + (i + 1/2, j + 1/2) dx;
// the lower half along the last axis moves up, the upper half down.
#include <cmath>

#include "scenes/scene.hpp"

namespace impsph {

Scene normal_impact(const SceneParams& p) {
  Scene sc;
  const double rho0 = 1.0, U = 1.0;
  const int dim = p.dim, nx = p.nx;
  sc.dx = 1.0 / nx;
  sc.h = p.hdx * sc.dx;
  sc.c0 = U / p.mach;
  sc.rho0 = rho0;
  sc.length = 1.0;
  sc.terms = Terms{};  // pressure only
  sc.count = 1;
  for (int d = 0; d < dim; ++d) sc.count *= std::size_t(nx);
  const double dx = sc.dx, mass = rho0 * std::pow(sc.dx, dim);
  sc.particle = [=](std::size_t q) {
    ParticleInit pi;
    std::size_t rest = q, last = 0;
    for (int d = 0; d < dim; ++d) {
      const std::size_t i = rest % std::size_t(nx);
      rest /= std::size_t(nx);
      pi.x[std::size_t(d)] = -0.5 + (double(i) + 0.5) * dx;
      last = i;
    }
    pi.u[std::size_t(dim - 1)] = last < std::size_t(nx / 2) ? U : -U;
    pi.rho = rho0;
    pi.m = mass;
    return pi;
  };
  return sc;
}

}  // namespace impsph
