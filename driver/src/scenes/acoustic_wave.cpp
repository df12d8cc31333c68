// A standing sound wave in the periodic box [0, 1)^dim along x, from rest: with k = 2 pi mode,
// w = c0 k and A the velocity amplitude over c0, the linear solution is
//   u_x = A c0 sin(k x) sin(w t),  rho = rho0 (1 + A cos(k x) cos(w t)),  other u = 0.
// rho0 = 1, c0 = 1 / Ma: --mach only sets the unit of speed (U = 1, as in the other scenes);
// in units of c0 and the box the wave does not depend on it. Particles sit on the lattice
// (i + 1/2) dx with volume dx^dim, their masses carry the initial density.
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "scenes/scene.hpp"

namespace impsph {

Scene acoustic_wave(const SceneParams& p) {
  // mode > nx / 2, not 2 mode > nx: that would overflow for a mode above INT_MAX / 2 and pass.
  if (p.mode > p.nx / 2)
    throw std::invalid_argument(fmt::format(
        "acoustic-wave: --mode {} needs at least 2 particles a wavelength (--nx >= {})", p.mode, 2LL * p.mode));
  const double pi = 3.14159265358979323846, rho0 = 1.0, A = p.amplitude;
  const int dim = p.dim, nx = p.nx;
  Scene sc = unit_box_lattice(dim, nx, p.hdx);
  sc.c0 = 1.0 / p.mach;
  sc.rho0 = rho0;
  sc.terms = Terms{};  // pressure only
  sc.domain = periodic_box(dim, 0.0, 1.0);
  const double dx = sc.dx, volume = std::pow(dx, dim), c0 = sc.c0, k = 2 * pi * p.mode, w = c0 * k;
  sc.particle = [=](std::size_t q) {
    ParticleInit pi;
    const auto i = lattice_index(q, nx, dim);
    for (int d = 0; d < dim; ++d) pi.x[std::size_t(d)] = (double(i[std::size_t(d)]) + 0.5) * dx;
    pi.rho = rho0 * (1 + A * std::cos(k * pi.x[0]));
    pi.volume = volume;
    return pi;
  };
  sc.exact.at = [=](const std::array<double, 3>& x, double t) {
    PointState s;
    s.u[0] = A * c0 * std::sin(k * x[0]) * std::sin(w * t);
    s.rho = rho0 * (1 + A * std::cos(k * x[0]) * std::cos(w * t));
    return s;
  };
  sc.exact.u_scale = A * c0 / std::sqrt(2.0);
  sc.exact.rho_scale = rho0 * A / std::sqrt(2.0);
  sc.perturbation = A;
  return sc;
}

}  // namespace impsph
