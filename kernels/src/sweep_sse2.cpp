// SIMD sweeps compiled for xsimd::sse2 (this file gets that arch's compiler flags).
#include "sweep_instances.hpp"

IMPSPH_SWEEP_INSTANCES(, xsimd::sse2)
