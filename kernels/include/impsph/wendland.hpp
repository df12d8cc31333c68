#pragma once
// Wendland C2 kernel with support 2h, as a small evaluator: the neighbour loop only needs
// support2() and grad_factor(); another kernel with the same members plugs into the same loop.
#include <cmath>
#include <stdexcept>
#include <string>

#include "impsph/simd_math.hpp"

namespace impsph {

template <class Real, int Dim>
struct WendlandC2 {
  static_assert(Dim == 2 || Dim == 3, "Wendland C2 is provided for 2D and 3D");

  explicit WendlandC2(Real smoothing_length) : h(smoothing_length) {
    if (!(h > Real(0)) || !std::isfinite(h))
      throw std::invalid_argument("WendlandC2: smoothing length h must be positive and finite, got " +
                                  std::to_string(h));
    const double pi = 3.14159265358979323846;
    const double hd = double(h);
    // Normalisation: int W dV = 1 (checked numerically in the tests).
    const double a = Dim == 2 ? 7.0 / (4.0 * pi * hd * hd) : 21.0 / (16.0 * pi * hd * hd * hd);
    alpha = Real(a);
    grad_coef = Real(-5.0 * a / (hd * hd));
    half_inv_h = Real(0.5 / hd);
    support = Real(2.0 * hd);
    support2_ = support * support;
  }

  Real support2() const { return support2_; }

  // W(r) from the squared distance.
  template <class T>
  T value(const T& r2) const {
    const T half_q = sqrt_of(r2) * T(half_inv_h);
    const T t = T(Real(1)) - half_q;
    const T t2 = t * t;
    return T(alpha) * (t2 * t2) * (T(Real(1)) + T(Real(4)) * half_q);
  }

  // F with grad_i W_ij = F (r_i - r_j): a polynomial in q, no division by r.
  template <class T>
  T grad_factor(const T& r2) const {
    const T t = T(Real(1)) - sqrt_of(r2) * T(half_inv_h);
    return T(grad_coef) * (t * t * t);
  }

  Real h;
  Real alpha;       // 7/(4 pi h^2) in 2D, 21/(16 pi h^3) in 3D
  Real grad_coef;   // -5 alpha / h^2
  Real half_inv_h;  // 1 / (2h): q/2 = r / (2h)
  Real support;     // 2h

 private:
  Real support2_;
};

}  // namespace impsph
