#pragma once
// The linear ("stiffened") EOS of the paper: p = c0^2 (rho - rho0).
#include <cmath>

#include "impsph/simd_math.hpp"
#include "model/eos/params.hpp"

namespace impsph {

template <class Real>
struct LinearEos {
  static constexpr const char* name = "linear";
  Real c0;
  Real rho0;

  LinearEos(Real c0_, Real rho0_) : c0(c0_), rho0(rho0_) {}
  explicit LinearEos(const EosParams& p) : c0(Real(p.c0)), rho0(Real(p.rho0)) {}

  template <class T>
  T pressure(const T& rho) const {
    return T(c0 * c0) * (rho - T(rho0));
  }

  // The density at pressure p.
  double density(double p) const { return double(rho0) + p / (double(c0) * double(c0)); }

  // dp/drho: the squared sound speed (the implicit step's acoustic preconditioner).
  double sound_speed2(double) const { return double(c0) * double(c0); }

  // e_c = c0^2 (ln(rho/rho0) + rho0/rho - 1) = c0^2 (log1p(y) - y/(1+y)), y = rho/rho0 - 1.
  // Near rho0 the two terms cancel to y^2/2: below |y| = 1e-2 the series
  // sum_{k>=2} (-1)^k (k-1)/k y^k (truncated after y^9, remainder < 1e-16 relative) is used.
  double specific_energy(double rho) const {
    const double c2 = double(c0) * double(c0);
    const double y = (rho - double(rho0)) / double(rho0);
    if (std::fabs(y) >= 1e-2) return c2 * (std::log1p(y) - y / (1.0 + y));
    double s = 0;
    for (int k = 9; k >= 2; --k) s = s * y + ((k % 2 == 0) ? 1.0 : -1.0) * double(k - 1) / k;
    return c2 * s * y * y;
  }

  // rho_a rho_b (e_c(b) - e_c(a)) / (b - a) = c0^2 (a g(x) - rho0) with x = (b - a)/a and
  // g(x) = (1 + x) log1p(x) / x, which is removable-singular at x = 0 (g -> 1, p -> p(a)).
  template <class T>
  T energy_consistent_pressure(const T& rho_a, const T& rho_b) const {
    const T x = (rho_b - rho_a) / rho_a;
    return T(c0 * c0) * (rho_a * quotient_factor(x) - T(rho0));
  }

  // Below |x| = 1e-2, g is its series 1 + sum_{k>=1} (-1)^(k+1) x^k / (k (k+1)), truncated after
  // x^8 (remainder < 1.2e-19 relative); above, log1p keeps the quotient free of cancellation.
  template <class T>
  static T quotient_factor(const T& x) {
    T s(Real(0));
    for (int k = 8; k >= 1; --k) s = s * x + T(Real((k % 2 == 1) ? 1.0 : -1.0) / Real(k * (k + 1)));
    const T series = T(Real(1)) + s * x;
    const auto large = abs_of(x) >= T(Real(1e-2));
    if (!any_of(large)) return series;
    return select_of(large, (T(Real(1)) + x) * log1p_of(x) / x, series);
  }
};

}  // namespace impsph
