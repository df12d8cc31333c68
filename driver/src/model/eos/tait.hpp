#pragma once
// The Tait EOS: p = B ((rho/rho0)^gamma - 1), B = rho0 c0^2 / gamma (c0 is the sound speed at rho0).
#include <algorithm>
#include <array>
#include <cmath>

#include "impsph/simd_math.hpp"
#include "model/eos/params.hpp"

namespace impsph {

template <class Real>
struct TaitEos {
  static constexpr const char* name = "tait";
  Real c0;
  Real rho0;
  Real gamma;

  TaitEos(Real c0_, Real rho0_, Real gamma_) : c0(c0_), rho0(rho0_), gamma(gamma_) {
    const double m = double(gamma) - 1;
    B_ = Real(double(rho0) * double(c0) * double(c0) / double(gamma));
    // g(x) = sum_k g_k x^k with g_k = e_k + e_{k-1}, e_k = C(m, k+1) / m (e_0 = 1; see below).
    double e = 1;
    for (int k = 1; k <= int(series_.size()); ++k) {
      const double prev = e;
      e *= (m - k) / (k + 1);
      series_[std::size_t(k - 1)] = Real(e + prev);
    }
    series_below_ = Real(1e-2 / std::max(1.0, m));
  }
  explicit TaitEos(const EosParams& p) : TaitEos(Real(p.c0), Real(p.rho0), Real(p.settings.gamma)) {}

  // B expm1(gamma log1p(y)), y = rho/rho0 - 1: relative accuracy also near rho0.
  template <class T>
  T pressure(const T& rho) const {
    return T(B_) * expm1_of(T(gamma) * log1p_of((rho - T(rho0)) / T(rho0)));
  }

  // dp/drho = c0^2 (rho/rho0)^(gamma - 1): the squared sound speed (the implicit step's acoustic
  // preconditioner).
  double sound_speed2(double rho) const {
    return double(c0) * double(c0) * std::pow(rho / double(rho0), double(gamma) - 1);
  }

  // The density at pressure p (NaN where p <= -B: no density holds that tension).
  double density(double p) const {
    return double(rho0) * std::exp(std::log1p(p / double(B_)) / double(gamma));
  }

  // e_c = int_rho0^rho p/s^2 ds = (B/rho0) ((r^m - 1)/m + 1/r - 1), r = rho/rho0, m = gamma - 1.
  // With L = ln r both terms cancel to first order; written as
  //   e_c = (c0^2 / gamma) L^2 (m psi(m L) + psi(-L)),  psi(z) = (e^z - 1 - z) / z^2 > 0,
  // nothing cancels (L = log1p(y) is exact to rounding). psi is its series below |z| = 1.
  double specific_energy(double rho) const {
    const double g = double(gamma), m = g - 1, c2 = double(c0) * double(c0);
    const double L = std::log1p((rho - double(rho0)) / double(rho0));
    return c2 / g * L * L * (m * psi(m * L) + psi(-L));
  }

  // rho_a rho_b (e_c(b) - e_c(a)) / (b - a) = B (r_a^gamma g(x) - 1), x = (b - a)/a, with
  //   g(x) = (1 + x) ((1 + x)^m - 1) / (m x),
  // removable-singular at x = 0 (g -> 1, p -> p(a)). Evaluated as p(a) + B r_a^gamma (g - 1), so
  // that the limit is p(a) exactly and p(a) keeps its relative accuracy.
  template <class T>
  T energy_consistent_pressure(const T& rho_a, const T& rho_b) const {
    const T x = (rho_b - rho_a) / rho_a;
    const T t = expm1_of(T(gamma) * log1p_of((rho_a - T(rho0)) / T(rho0)));  // r_a^gamma - 1
    return T(B_) * (t + (T(Real(1)) + t) * excess_factor(x));
  }

  // g(x) - 1. Below |x| max(1, m) = 1e-2 the series sum_{k=1..8} g_k x^k: |e_k| <= max(1, m)^k,
  // so |g_k x^k| <= 2 (1e-2)^k and the remainder is below 2.1e-18 relative to g. Above,
  // (1 + x) expm1(m log1p(x)) / (m x), a product and quotient of factors exact to rounding.
  template <class T>
  T excess_factor(const T& x) const {
    T s(series_.back());
    for (int k = int(series_.size()) - 2; k >= 0; --k) s = s * x + T(series_[std::size_t(k)]);
    const T series = s * x;
    const auto large = abs_of(x) >= T(series_below_);
    if (!any_of(large)) return series;
    const T m(gamma - Real(1));
    const T one(Real(1));
    return select_of(large, (one + x) * expm1_of(m * log1p_of(x)) / (m * x) - one, series);
  }

  Real bulk_modulus() const { return B_; }
  Real series_below() const { return series_below_; }

 private:
  // (e^z - 1 - z) / z^2: below |z| = 1 its series sum_k z^k / (k+2)!, truncated after z^17
  // (remainder < 1.2e-18 relative: psi >= psi(-1) = 0.37); above, the direct form, which loses
  // at most a factor (|e^z - 1| + |z|) / (e^z - 1 - z) <= 4.4 to cancellation.
  static double psi(double z) {
    if (std::fabs(z) >= 1) return (std::expm1(z) - z) / (z * z);
    double f = 1;  // (k + 2)! for k = 17
    for (int j = 2; j <= 19; ++j) f *= j;
    double s = 0;
    for (int k = 17; k >= 0; --k) {
      s = s * z + 1.0 / f;
      f /= (k + 2);
    }
    return s;
  }

  Real B_;
  std::array<Real, 8> series_{};
  Real series_below_;
};

}  // namespace impsph
