#pragma once
// The skew-adjoint SPH operator pair on a sorted cell list, separately or fused in one sweep.
//
// Path tags select the implementation: ScalarPath is the plain reference loop; SimdPath runs the
// xsimd loop compiled for several architectures and picked at run time (simd_arch()).
// Inputs are read for all n_total particles (owned and ghosts), outputs written for the n_owned.
#include <array>
#include <string>
#include <vector>

#include "impsph/cell_list.hpp"
#include "impsph/particles.hpp"
#include "impsph/wendland.hpp"

namespace impsph {

struct ScalarPath {};
struct SimdPath {};

// What the operators verify before a sweep. full: sizes, pointers and that every input value is
// finite (volumes positive), naming the first bad particle; structure: sizes and pointers only,
// for callers that guarantee finite inputs themselves (one pass over the inputs saved).
enum class InputCheck { full, structure };

// <grad p>: reads x, vol, p.
template <class Real, int Dim, class Path>
void gradient(Path, const CellList<Real, Dim>& cells, const WendlandC2<Real, Dim>& kernel,
              const ParticleView<Real, Dim>& in, const RateView<Real, Dim>& out,
              InputCheck check = InputCheck::full);

// <div u>: reads x, vol, u.
template <class Real, int Dim, class Path>
void divergence(Path, const CellList<Real, Dim>& cells, const WendlandC2<Real, Dim>& kernel,
                const ParticleView<Real, Dim>& in, const RateView<Real, Dim>& out,
                InputCheck check = InputCheck::full);

// Both from one neighbour sweep: reads x, vol, p, u.
template <class Real, int Dim, class Path>
void grad_div(Path, const CellList<Real, Dim>& cells, const WendlandC2<Real, Dim>& kernel,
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
