#pragma once
// The SIMD sweeps the library compiles: every operator evaluator with the Wendland kernel, float
// and double, 2D and 3D. Each per-arch translation unit instantiates them with its own flags;
// operators.cpp only declares them (extern), so no AVX code leaks into baseline code.
#include "impsph/evaluators.hpp"
#include "impsph/pair_loop.hpp"
#include "impsph/wendland.hpp"

#define IMPSPH_SWEEP_ONE(EXT, ARCH, REAL, DIM, EVAL)                                              \
  EXT template void impsph::SimdSweep::operator()<ARCH, REAL, DIM, impsph::WendlandC2<REAL, DIM>, \
                                                  impsph::EVAL<REAL, DIM>>(                        \
      ARCH, const impsph::CellList<REAL, DIM>&, const impsph::WendlandC2<REAL, DIM>&,             \
      const std::array<const REAL*, DIM>&, const impsph::EVAL<REAL, DIM>&) const;

#define IMPSPH_SWEEP_EVALS(EXT, ARCH, REAL, DIM)            \
  IMPSPH_SWEEP_ONE(EXT, ARCH, REAL, DIM, GradientEvaluator)   \
  IMPSPH_SWEEP_ONE(EXT, ARCH, REAL, DIM, DivergenceEvaluator) \
  IMPSPH_SWEEP_ONE(EXT, ARCH, REAL, DIM, GradDivEvaluator)

#define IMPSPH_SWEEP_INSTANCES(EXT, ARCH)    \
  IMPSPH_SWEEP_EVALS(EXT, ARCH, float, 2)  \
  IMPSPH_SWEEP_EVALS(EXT, ARCH, float, 3)  \
  IMPSPH_SWEEP_EVALS(EXT, ARCH, double, 2) \
  IMPSPH_SWEEP_EVALS(EXT, ARCH, double, 3)
