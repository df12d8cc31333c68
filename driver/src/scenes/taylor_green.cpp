// The inviscid Taylor-Green vortex in the periodic unit square [0, 1)^2: the steady solution of
// the incompressible Euler equations
//   u = U sin(2 pi x) cos(2 pi y),  v = -U cos(2 pi x) sin(2 pi y),
//   p = (rho0 U^2 / 4) (cos(4 pi x) + cos(4 pi y)),
// with U = 1, rho0 = 1, c0 = U / Ma, and the density the EOS gives at p. Particles sit on the
// lattice (i + 1/2) dx with volume dx^2. The weakly-compressible flow follows it to O(Ma^2).
#include <cmath>
#include <stdexcept>

#include "scenes/scene.hpp"

namespace impsph {

Scene taylor_green(const SceneParams& p) {
  if (p.dim != 2) throw std::invalid_argument("taylor-green: the vortex is two-dimensional (--dim 2)");
  const double pi = 3.14159265358979323846, rho0 = 1.0, U = 1.0, k = 2 * pi;
  const int nx = p.nx;
  Scene sc = unit_box_lattice(2, nx, p.hdx);
  sc.c0 = U / p.mach;
  sc.rho0 = rho0;
  sc.terms = Terms{};  // pressure only
  sc.domain = periodic_box(2, 0.0, 1.0);
  const auto steady = [=](const std::array<double, 3>& x) {
    PointState s;
    s.u[0] = U * std::sin(k * x[0]) * std::cos(k * x[1]);
    s.u[1] = -U * std::cos(k * x[0]) * std::sin(k * x[1]);
    s.p = rho0 * U * U / 4 * (std::cos(2 * k * x[0]) + std::cos(2 * k * x[1]));
    return s;
  };
  const double dx = sc.dx;
  sc.particle = [=](std::size_t q) {
    ParticleInit pi;
    const auto i = lattice_index(q, nx, 2);
    for (int d = 0; d < 2; ++d) pi.x[std::size_t(d)] = (double(i[std::size_t(d)]) + 0.5) * dx;
    static_cast<PointState&>(pi) = steady(pi.x);
    pi.volume = dx * dx;
    return pi;
  };
  sc.exact.at = [=](const std::array<double, 3>& x, double) { return steady(x); };
  // RMS of the velocity U / sqrt(2); of the density perturbation p / c0^2 to leading order in Ma.
  sc.exact.u_scale = U / std::sqrt(2.0);
  sc.exact.rho_scale = rho0 * p.mach * p.mach / 4;
  sc.perturbation = p.mach * p.mach / 4;
  sc.perturbation_mach_power = 2;
  return sc;
}

}  // namespace impsph
