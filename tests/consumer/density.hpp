#pragma once
// A host code's own kernel and evaluator: the SPH density summation rho_i = sum_j m_j W(r_ij)
// (the self pair included), run through impsph's dispatched SIMD sweep.
#include <array>
#include <cstddef>

#include <impsph/impsph.hpp>

// The traversal hands the evaluator the kernel's grad_factor(r2); this kernel returns W itself.
struct DensityKernel {
  impsph::WendlandC2<double, 2> w;
  double support;
  explicit DensityKernel(double h) : w(h), support(w.support) {}
  double support2() const { return w.support2(); }
  template <class T>
  T grad_factor(const T& r2) const {
    return w.value(r2);
  }
};

struct DensityEvaluator {
  const double* m;
  double* rho;
  static constexpr int n_centre = 1;
  static constexpr int n_acc = 1;
  std::array<const double*, n_centre> centre_fields() const { return {m}; }
  template <class T, class Load>
  void pair(const std::array<T, n_centre>&, const Load& load, std::size_t j, const std::array<T, 2>&, const T& w,
            std::array<T, n_acc>& acc) const {
    acc[0] = impsph::mul_add(load(m, j), w, acc[0]);
  }
  void finish(std::size_t i, const std::array<double, n_acc>& acc) const { rho[i] = acc[0]; }
};

IMPSPH_SWEEP_DECLARE(double, 2, DensityKernel, DensityEvaluator)
