// The normal impact ("How to train your IMP"; AQUAgpusph examples/2D/normal_impact): two halves
// of the square [-0.5, 0.5]^2 (the cube in 3D) moving head on at U = 1, rho0 = 1, c0 = U / Ma;
// no boundaries, no gravity, no viscosity. Particle (i, j) sits at -0.5 + (i + 1/2, j + 1/2) dx;
// the lower half along the last axis moves up, the upper half down.
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "scenes/scene.hpp"

namespace impsph {

Scene normal_impact(const SceneParams& p) {
  // The halves meet between two rows of particles.
  if (p.nx % 2 != 0) throw std::invalid_argument(fmt::format("normal-impact: --nx must be even (got {})", p.nx));
  const double rho0 = 1.0, U = 1.0;
  const int dim = p.dim, nx = p.nx;
  Scene sc = unit_box_lattice(dim, nx, p.hdx);
  sc.c0 = U / p.mach;
  sc.rho0 = rho0;
  sc.terms = Terms{};  // pressure only
  sc.perturbation = U / sc.c0;  // the impact's pressure rho0 c0 U
  sc.perturbation_mach_power = 1;
  const double dx = sc.dx, volume = std::pow(sc.dx, dim);
  sc.particle = [=](std::size_t q) {
    ParticleInit pi;
    const auto i = lattice_index(q, nx, dim);
    for (int d = 0; d < dim; ++d) pi.x[std::size_t(d)] = -0.5 + (double(i[std::size_t(d)]) + 0.5) * dx;
    pi.u[std::size_t(dim - 1)] = i[std::size_t(dim - 1)] < std::size_t(nx / 2) ? U : -U;
    pi.rho = rho0;
    pi.volume = volume;
    return pi;
  };
  return sc;
}

}  // namespace impsph
