// SIMD sweeps compiled for xsimd::fma3<xsimd::avx2> (this file gets that arch's compiler flags).
#include "sweep_instances.hpp"

IMPSPH_SWEEP_INSTANCES(, xsimd::fma3<xsimd::avx2>)
