#pragma once
// The mid-point rules of the IMP step: how rho_mid and p_mid follow from rho_n and rho_{n+1}.
// This is the only place where the old and the new IMP differ.
#include <cmath>

namespace impsph {

// Old IMP (Cercos-Pita et al. 2023, as in AQUAgpusph): arithmetic mean, p from the EOS.
// The integrated energy is conserved, the state energy E_k + E_c(rho) drifts.
struct ArithmeticMidpoint {
  static constexpr const char* scheme = "imp-arithmetic";
  // The mid state exists while rho_mid > 0 (an iterate's rho_n+1 may dip below zero).
  template <class Real>
  static bool defined(Real rho_n, Real rho_n1) {
    return rho_n + rho_n1 > Real(0) && std::isfinite(rho_n1);
  }
  template <class Real>
  static Real density(Real rho_n, Real rho_n1) {
    return Real(0.5) * (rho_n + rho_n1);
  }
  template <class Eos, class Real>
  static Real pressure(const Eos& eos, Real rho_n, Real rho_n1) {
    return eos.pressure(density(rho_n, rho_n1));
  }
};

// New IMP ("How to train your IMP"): the geometric mean makes m/rho_mid the volume for which
// the compression power matches (V_n+1 - V_n)/dt, and the energy-consistent pressure makes
// sum m (e_c(rho_n+1) - e_c(rho_n)) = dt P_c exactly: the state energy is conserved.
struct GeometricMidpoint {
  static constexpr const char* scheme = "imp-geometric";
  // sqrt(rho_n rho_n+1) and log(rho_n+1 / rho_n) need rho_n+1 > 0.
  template <class Real>
  static bool defined(Real, Real rho_n1) {
    return rho_n1 > Real(0) && std::isfinite(rho_n1);
  }
  template <class Real>
  static Real density(Real rho_n, Real rho_n1) {
    return std::sqrt(rho_n * rho_n1);
  }
  template <class Eos, class Real>
  static Real pressure(const Eos& eos, Real rho_n, Real rho_n1) {
    return eos.energy_consistent_pressure(rho_n, rho_n1);
  }
};

}  // namespace impsph
