#pragma once
// The mid-point rules of the IMP step: how rho_mid and p_mid follow from rho_n and rho_{n+1}.
// This is the only place where the old and the new IMP differ. Written for any value type T (a
// Real or an xsimd batch: the IMP evaluates them a batch of particles at a time).
#include <cmath>

#include "impsph/simd_math.hpp"

namespace impsph {

// Old IMP (Cercos-Pita et al. 2023, as in AQUAgpusph): arithmetic mean, p from the EOS.
// The integrated energy is conserved, the state energy E_k + E_c(rho) drifts.
struct ArithmeticMidpoint {
  static constexpr const char* scheme = "imp-arithmetic";
  // The mid state exists while rho_mid > 0 (an iterate's rho_n+1 may dip below zero).
  template <class T>
  static auto defined(const T& rho_n, const T& rho_n1) {
    return (rho_n + rho_n1 > T(0)) && finite_of(rho_n1);
  }
  template <class T>
  static T density(const T& rho_n, const T& rho_n1) {
    return T(0.5) * (rho_n + rho_n1);
  }
  template <class Eos, class T>
  static T pressure(const Eos& eos, const T& rho_n, const T& rho_n1) {
    return eos.pressure(density(rho_n, rho_n1));
  }
};

// New IMP ("How to train your IMP"): the geometric mean makes m/rho_mid the volume for which
// the compression power matches (V_n+1 - V_n)/dt, and the energy-consistent pressure makes
// sum m (e_c(rho_n+1) - e_c(rho_n)) = dt P_c exactly: the state energy is conserved.
struct GeometricMidpoint {
  static constexpr const char* scheme = "imp-geometric";
  // sqrt(rho_n rho_n+1) and log(rho_n+1 / rho_n) need rho_n+1 > 0.
  template <class T>
  static auto defined(const T&, const T& rho_n1) {
    return (rho_n1 > T(0)) && finite_of(rho_n1);
  }
  template <class T>
  static T density(const T& rho_n, const T& rho_n1) {
    return sqrt_of(rho_n * rho_n1);
  }
  template <class Eos, class T>
  static T pressure(const Eos& eos, const T& rho_n, const T& rho_n1) {
    return eos.energy_consistent_pressure(rho_n, rho_n1);
  }
};

}  // namespace impsph
