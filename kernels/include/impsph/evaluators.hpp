#pragma once
// Pair physics of the skew-adjoint operator pair (V_j = m_j / rho_j, F_ij from the kernel,
// grad_i W_ij = F_ij (r_i - r_j)):
//
//   <grad p>_i = sum_j V_j (p_i + p_j) grad_i W_ij
//   <div u>_i  = sum_j V_j (u_j - u_i) . grad_i W_ij
//
// Each evaluator is a small struct holding its fields. pair() is written once for any value type
// T (a plain Real or an xsimd batch), so the scalar reference path and every SIMD arch run the
// same physics. The neighbour loop (pair_loop.hpp) supplies dx = r_i - r_j, the masked kernel
// factor f (zero outside the support) and a loader for j-contiguous fields.
#include <array>
#include <cstddef>

#include "impsph/simd_math.hpp"

namespace impsph {

template <class Real, int Dim>
struct GradientEvaluator {
  const Real* vol;
  const Real* p;
  std::array<Real*, Dim> grad;

  static constexpr int n_centre = 1;
  static constexpr int n_acc = Dim;
  std::array<const Real*, n_centre> centre_fields() const { return {p}; }

  template <class T, class Load>
  void pair(const std::array<T, n_centre>& ci, const Load& load, std::size_t j,
            const std::array<T, Dim>& dx, const T& f, std::array<T, n_acc>& acc) const {
    const T s = load(vol, j) * f * (ci[0] + load(p, j));
    for (int d = 0; d < Dim; ++d) acc[d] = mul_add(s, dx[d], acc[d]);
  }
  void finish(std::size_t i, const std::array<Real, n_acc>& acc) const {
    for (int d = 0; d < Dim; ++d) grad[d][i] = acc[d];
  }
};

template <class Real, int Dim>
struct DivergenceEvaluator {
  const Real* vol;
  std::array<const Real*, Dim> u;
  Real* div;

  static constexpr int n_centre = Dim;
  static constexpr int n_acc = 1;
  std::array<const Real*, n_centre> centre_fields() const { return u; }

  template <class T, class Load>
  void pair(const std::array<T, n_centre>& ci, const Load& load, std::size_t j,
            const std::array<T, Dim>& dx, const T& f, std::array<T, n_acc>& acc) const {
    T du_dx = (load(u[0], j) - ci[0]) * dx[0];
    for (int d = 1; d < Dim; ++d) du_dx = mul_add(load(u[d], j) - ci[d], dx[d], du_dx);
    acc[0] = mul_add(load(vol, j) * f, du_dx, acc[0]);
  }
  void finish(std::size_t i, const std::array<Real, n_acc>& acc) const { div[i] = acc[0]; }
};

// Both operators from one neighbour sweep.
template <class Real, int Dim>
struct GradDivEvaluator {
  const Real* vol;
  const Real* p;
  std::array<const Real*, Dim> u;
  std::array<Real*, Dim> grad;
  Real* div;

  static constexpr int n_centre = 1 + Dim;
  static constexpr int n_acc = Dim + 1;
  std::array<const Real*, n_centre> centre_fields() const {
    std::array<const Real*, n_centre> c;
    c[0] = p;
    for (int d = 0; d < Dim; ++d) c[1 + d] = u[d];
    return c;
  }

  template <class T, class Load>
  void pair(const std::array<T, n_centre>& ci, const Load& load, std::size_t j,
            const std::array<T, Dim>& dx, const T& f, std::array<T, n_acc>& acc) const {
    const T vf = load(vol, j) * f;
    const T s = vf * (ci[0] + load(p, j));
    T du_dx = (load(u[0], j) - ci[1]) * dx[0];
    for (int d = 1; d < Dim; ++d) du_dx = mul_add(load(u[d], j) - ci[1 + d], dx[d], du_dx);
    for (int d = 0; d < Dim; ++d) acc[d] = mul_add(s, dx[d], acc[d]);
    acc[Dim] = mul_add(vf, du_dx, acc[Dim]);
  }
  void finish(std::size_t i, const std::array<Real, n_acc>& acc) const {
    for (int d = 0; d < Dim; ++d) grad[d][i] = acc[d];
    div[i] = acc[Dim];
  }
};

}  // namespace impsph
