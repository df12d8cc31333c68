#pragma once
// The model: pressure forces only (the normal impact needs no more).
//   du/dt = -<grad p> / rho,  drho/dt = -rho <div u>,  V = m / rho
// evaluated at whatever state the integrator hands in (the IMP's mid point, an RK stage, ...),
// with the kinetic and compression powers of that state:
//   P_k = -sum V <grad p>.u,  P_c = -sum V p <div u>   (P_k + P_c = 0 by skew-adjointness)
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "eos.hpp"
#include "impsph/reduce.hpp"
#include "neighbourhood.hpp"
#include "state.hpp"

namespace impsph {

// A scene states the terms it needs; the driver refuses what it does not model.
struct Terms {
  bool pressure = true;
  bool viscosity = false;
  bool gravity = false;
  bool boundaries = false;
};

inline void check_supported(const Terms& t) {
  if (!t.pressure || t.viscosity || t.gravity || t.boundaries)
    throw std::invalid_argument("the scene needs terms impsph does not model (only pressure forces are)");
}

struct Powers {
  double kinetic = 0;
  double compression = 0;
};

// Raised when the state stops being physical; the driver reports it with the step.
struct Diverged : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <class Real, int Dim>
struct RateWork {
  Vectors<Real, Dim> grad;
  AlignedVector<Real> div;
  void resize(std::size_t n) {
    for (auto& g : grad) g.assign(n, Real(0));
    div.assign(n, Real(0));
  }
  template <class Nb>
  void register_with(Nb& nb) {
    for (auto& g : grad) nb.register_field(g);
    nb.register_field(div);
  }
};

// The model's rates from the operators at particle i: du/dt = -<grad p>/rho, drho/dt = -rho <div u>.
template <class Real, int Dim>
inline void model_rates(const RateWork<Real, Dim>& w, const AlignedVector<Real>& rho, std::size_t i,
                        Vectors<Real, Dim>& a, AlignedVector<Real>& d) {
  for (int k = 0; k < Dim; ++k) a[k][i] = -w.grad[k][i] / rho[i];
  d[i] = -rho[i] * w.div[i];
}

// Particle i's share of the kinetic and compression powers: -V <grad p>.u and -V p <div u>.
template <class Real, int Dim>
inline std::array<double, 2> particle_powers(const RateWork<Real, Dim>& w, const Vectors<Real, Dim>& u,
                                             const AlignedVector<Real>& vol, const AlignedVector<Real>& p,
                                             std::size_t i) {
  double gu = 0;
  for (int k = 0; k < Dim; ++k) gu += double(w.grad[k][i]) * double(u[k][i]);
  return {-double(vol[i]) * gu, -double(vol[i]) * double(p[i]) * double(w.div[i])};
}

// a, d and the powers at a state (x, u, rho_eff, p, vol = m / rho_eff). The IMP passes its
// mid-point values and fuses the same per-particle pieces with its residual instead.
template <class Real, int Dim>
Powers pressure_rates(Neighbourhood<Real, Dim>& nb, Vectors<Real, Dim>& x, const Vectors<Real, Dim>& u,
                      const AlignedVector<Real>& rho_eff, const AlignedVector<Real>& vol,
                      const AlignedVector<Real>& p, RateWork<Real, Dim>& w, Vectors<Real, Dim>& a,
                      AlignedVector<Real>& d) {
  nb.sweep(x, u, vol, p, w.grad, w.div);
  const auto s = deterministic_sums<2>(rho_eff.size(), [&](std::size_t i) {
    model_rates(w, rho_eff, i, a, d);
    return particle_powers(w, u, vol, p, i);
  });
  return {s[0], s[1]};
}

template <class Real, int Dim>
struct Energies {
  double kinetic = 0;
  double compression = 0;
  double total() const { return kinetic + compression; }
};

template <class Real, int Dim, class Eos>
Energies<Real, Dim> state_energies(const Vectors<Real, Dim>& u, const AlignedVector<Real>& rho,
                                   const AlignedVector<Real>& m, const Eos& eos) {
  const auto s = deterministic_sums<2>(rho.size(), [&](std::size_t i) {
    double u2 = 0;
    for (int k = 0; k < Dim; ++k) u2 += double(u[k][i]) * double(u[k][i]);
    return std::array<double, 2>{0.5 * double(m[i]) * u2, double(m[i]) * eos.specific_energy(double(rho[i]))};
  });
  return {s[0], s[1]};
}

// Throws Diverged if any density is not positive or any field is not finite.
template <class Real, int Dim>
void check_physical(const Vectors<Real, Dim>& x, const Vectors<Real, Dim>& u,
                    const AlignedVector<Real>& rho, const std::string& where) {
  const std::size_t n = rho.size();
  long long bad = -1;
#pragma omp parallel for schedule(static) reduction(max : bad)
  for (std::size_t i = 0; i < n; ++i) {
    bool ok = rho[i] > Real(0) && std::isfinite(rho[i]);
    for (int k = 0; k < Dim; ++k) ok = ok && std::isfinite(x[k][i]) && std::isfinite(u[k][i]);
    if (!ok) bad = std::max(bad, (long long)i);
  }
  if (bad >= 0) {
    const std::size_t i = std::size_t(bad);
    throw Diverged(where + ": particle state no longer physical (density " + std::to_string(double(rho[i])) +
                   (std::isfinite(x[0][i]) && std::isfinite(u[0][i]) ? "" : ", non-finite position or velocity") + ")");
  }
}

}  // namespace impsph
