#pragma once
// Wendland C2 kernel with support 2h, as a small evaluator. The kernel interface the neighbour
// traversal (pair_loop.hpp) and the operators need is only:
//   Real support;                                  the interaction radius (cell list radius >= it)
//   Real support2() const;                         support^2
//   template <class T> T grad_factor(const T& r2) const;
//                                                  F with grad_i W_ij = F (r_i - r_j), for T = Real
//                                                  and for any xsimd batch of Real
// so another kernel with these members plugs into the same loop (sweep.hpp).
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include "impsph/simd_math.hpp"

namespace impsph {

template <class Real, int Dim>
struct WendlandC2 {
  static_assert(Dim == 2 || Dim == 3, "Wendland C2 is provided for 2D and 3D");

  // Throws std::invalid_argument, naming h, unless h is positive and finite and every constant
  // below is a normal number in Real.
  explicit WendlandC2(Real smoothing_length) : h(smoothing_length) {
    if (!(h > Real(0)) || !std::isfinite(h))
      throw std::invalid_argument("WendlandC2: smoothing length h must be positive and finite, got " + str(h));
    const double pi = 3.14159265358979323846;
    const double hd = double(h);
    // Normalisation: int W dV = 1 (checked numerically in the tests).
    const double a = Dim == 2 ? 7.0 / (4.0 * pi * hd * hd) : 21.0 / (16.0 * pi * hd * hd * hd);
    // An h whose powers overflow (tiny h: the gradient coefficient ~ h^-(Dim+2) becomes inf and
    // the sweep returns NaN) or underflow into subnormals (huge h: silent loss of precision) is
    // refused. Checked in double before the conversion (an out-of-range double -> float
    // conversion is undefined).
    alpha = checked("alpha", a);
    grad_coef = checked("grad_coef", -5.0 * a / (hd * hd));
    half_inv_h = checked("half_inv_h", 0.5 / hd);
    support = checked("support", 2.0 * hd);
    support2_ = checked("support^2", double(support) * double(support));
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
    const T t = nmul_add(sqrt_of(r2), T(half_inv_h), T(Real(1)));
    return T(grad_coef) * (t * t * t);
  }

  Real h;
  Real alpha;       // 7/(4 pi h^2) in 2D, 21/(16 pi h^3) in 3D
  Real grad_coef;   // -5 alpha / h^2
  Real half_inv_h;  // 1 / (2h): q/2 = r / (2h)
  Real support;     // 2h

 private:
  Real checked(const char* name, double v) const {
    const double lo = double(std::numeric_limits<Real>::min()), hi = double(std::numeric_limits<Real>::max());
    const Real r = std::fabs(v) >= lo && std::fabs(v) <= hi ? Real(v) : Real(0);
    if (!std::isnormal(r))
      throw std::invalid_argument("WendlandC2: smoothing length h = " + str(h) +
                                  " is out of range for this floating-point type: the constant " + name + " = " +
                                  str(v) + " is not a normal " + (sizeof(Real) == 4 ? "float" : "double"));
    return r;
  }
  template <class V>
  static std::string str(V v) {
    std::ostringstream s;
    s.precision(std::numeric_limits<V>::max_digits10);
    s << v;
    return s.str();
  }
  Real support2_;
};

}  // namespace impsph
