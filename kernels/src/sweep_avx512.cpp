// SIMD sweeps compiled for xsimd::avx512bw (this file gets that arch's compiler flags).
#include "sweep_instances.hpp"

IMPSPH_SWEEP_INSTANCES(, xsimd::avx512bw)
