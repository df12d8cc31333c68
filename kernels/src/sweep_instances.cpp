// The library's SIMD sweeps: every operator evaluator with the Wendland kernel, float and
// double, 2D and 3D. impsph_add_simd_sources() compiles this file once per arch with that arch's
// flags and IMPSPH_SIMD_ARCH; operators.cpp only declares them (sweep_instances.hpp).
#include "sweep_instances.hpp"

IMPSPH_OPERATOR_SWEEPS(IMPSPH_SWEEP_INSTANTIATE)
