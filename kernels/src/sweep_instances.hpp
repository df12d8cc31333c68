#pragma once
// The SIMD sweeps the library compiles: every operator evaluator with SphKernel, float
// and double, 2D and 3D (IMPSPH_OPERATOR_SWEEPS(IMPSPH_SWEEP_DECLARE) in operators.cpp,
// IMPSPH_OPERATOR_SWEEPS(IMPSPH_SWEEP_INSTANTIATE) in the per-arch sweep_instances.cpp).
#include "impsph/evaluators.hpp"
#include "impsph/sweep.hpp"
#include "impsph/operators.hpp"

namespace impsph::instances {
template <class Real, int Dim>
using W = SphKernel<Real, Dim>;
using W_f2 = W<float, 2>;
using W_f3 = W<float, 3>;
using W_d2 = W<double, 2>;
using W_d3 = W<double, 3>;
using G_f2 = GradientEvaluator<float, 2>;
using G_f3 = GradientEvaluator<float, 3>;
using G_d2 = GradientEvaluator<double, 2>;
using G_d3 = GradientEvaluator<double, 3>;
using D_f2 = DivergenceEvaluator<float, 2>;
using D_f3 = DivergenceEvaluator<float, 3>;
using D_d2 = DivergenceEvaluator<double, 2>;
using D_d3 = DivergenceEvaluator<double, 3>;
using GD_f2 = GradDivEvaluator<float, 2>;
using GD_f3 = GradDivEvaluator<float, 3>;
using GD_d2 = GradDivEvaluator<double, 2>;
using GD_d3 = GradDivEvaluator<double, 3>;
}  // namespace impsph::instances

#define IMPSPH_OPERATOR_SWEEPS_ONE_(M, REAL, DIM, S)       \
  M(REAL, DIM, impsph::instances::W_##S, impsph::instances::G_##S) \
  M(REAL, DIM, impsph::instances::W_##S, impsph::instances::D_##S) \
  M(REAL, DIM, impsph::instances::W_##S, impsph::instances::GD_##S)

#define IMPSPH_OPERATOR_SWEEPS(M)                \
  IMPSPH_OPERATOR_SWEEPS_ONE_(M, float, 2, f2)   \
  IMPSPH_OPERATOR_SWEEPS_ONE_(M, float, 3, f3)   \
  IMPSPH_OPERATOR_SWEEPS_ONE_(M, double, 2, d2)  \
  IMPSPH_OPERATOR_SWEEPS_ONE_(M, double, 3, d3)
