// Compiled once per SIMD arch by impsph_add_simd_sources() (CMakeLists.txt).
#include "density.hpp"

IMPSPH_SWEEP_INSTANTIATE(double, 2, DensityKernel, DensityEvaluator)
