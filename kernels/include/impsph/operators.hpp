#pragma once
// The skew-adjoint SPH operator pair on a sorted cell list, separately or fused in one sweep.
//
// Path tags select the implementation: ScalarPath is the plain reference loop; SimdPath runs the
// xsimd loop compiled for several architectures and picked at run time (simd_arch()). Both are
// policies of one traversal (pair_loop.hpp). The kernel is a template parameter (any struct with
// the kernel interface, wendland.hpp); the library instantiates the operators for SphKernel, a
// host code runs other kernels or its own pair physics with sweep.hpp.
// Inputs are read for all n_total particles (owned and ghosts), outputs written for the n_owned.
//
// Exceptions: std::invalid_argument (message: the operator, the problem, the particle where one
// is at fault) for a view that does not match the cell list, null fields, a kernel support above
// the cell list's radius and, in the checked mode, non-finite input, a volume <= 0 and positions
// that moved more than skin/2 since the cell list's last sort.
#include <array>
#include <string>
#include <vector>

#include "impsph/cell_list.hpp"
#include "impsph/particles.hpp"
#include "impsph/wendland.hpp"

namespace impsph {

// The kernel the library compiles its operators and SIMD sweeps for (operators.cpp,
// sweep_instances.hpp) and the driver's model uses: the one place it is named.
template <class Real, int Dim>
using SphKernel = WendlandC2<Real, Dim>;

struct ScalarPath {};
struct SimdPath {};

// What the operators verify before a sweep. full: sizes, pointers, that every input value is
// finite (volumes positive) and that no particle moved more than skin/2 since the cell list's
// last sort (else pairs would be missed), naming the first bad particle: two O(N) passes.
// structure: sizes and pointers only, for callers that guarantee these themselves.
enum class InputCheck { full, structure };

// <grad p>: reads x, vol, p.
template <class Real, int Dim, class Path, class Kernel>
void gradient(Path, const CellList<Real, Dim>& cells, const Kernel& kernel,
              const ParticleView<Real, Dim>& in, const RateView<Real, Dim>& out,
              InputCheck check = InputCheck::full);

// <div u>: reads x, vol, u.
template <class Real, int Dim, class Path, class Kernel>
void divergence(Path, const CellList<Real, Dim>& cells, const Kernel& kernel,
                const ParticleView<Real, Dim>& in, const RateView<Real, Dim>& out,
                InputCheck check = InputCheck::full);

// Both from one neighbour sweep: reads x, vol, p, u.
template <class Real, int Dim, class Path, class Kernel>
void grad_div(Path, const CellList<Real, Dim>& cells, const Kernel& kernel,
              const ParticleView<Real, Dim>& in, const RateView<Real, Dim>& out,
              InputCheck check = InputCheck::full);

// SIMD architecture used by SimdPath: "avx512", "avx2+fma", "sse2" (x86-64) or the build's
// default arch elsewhere. The best one the CPU supports is chosen unless the environment variable
// IMPSPH_SIMD or set_simd_arch() names another.
std::string simd_arch();
std::vector<std::string> available_simd_archs();
// Throws std::invalid_argument for an unknown or unsupported name; "best" restores the default.
void set_simd_arch(const std::string& name);
// Lanes of a batch of Real for the current arch.
template <class Real>
std::size_t simd_width();

}  // namespace impsph
