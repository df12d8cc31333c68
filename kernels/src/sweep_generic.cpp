// SIMD sweeps for non-x86 builds: the best arch the compiler targets.
#include "sweep_instances.hpp"

IMPSPH_SWEEP_INSTANCES(, xsimd::default_arch)
