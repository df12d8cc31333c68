#pragma once
// Running a host code's own kernel and pair evaluator through the library's neighbour traversal,
// on the SIMD architecture the library dispatches to (simd_arch()), or on the scalar path.
//
//   impsph::sweep(impsph::SimdPath{}, cells, kernel, positions, evaluator);
//   impsph::sweep(impsph::ScalarPath{}, cells, kernel, positions, evaluator);
//
// kernel: any struct with the kernel interface (wendland.hpp: support, support2(), grad_factor()).
// evaluator: any struct like those of evaluators.hpp: n_centre, n_acc, centre_fields(), a pair()
// template written for T = Real and for xsimd batches, finish(i, sums). positions: the cell
// list's (sorted) positions, valid for it (cell_list.hpp, "Pair list").
//
// The SIMD path needs the traversal compiled for every arch with that arch's flags. With CMake:
//
//   find_package(impsph)                     # provides impsph_add_simd_sources()
//   add_executable(host main.cpp)
//   impsph_add_simd_sources(host my_sweeps.cpp)   # compiled once per arch, flags + IMPSPH_SIMD_ARCH
//
// A header seen by both files declares the instantiations (no type argument may contain a comma:
// use an alias for e.g. WendlandC2<float, 2>):
//
//   using MyKernel = impsph::WendlandC2<float, 2>;
//   IMPSPH_SWEEP_DECLARE(float, 2, MyKernel, MyEvaluator)      // extern templates, every arch
//
// and my_sweeps.cpp defines them for the arch it is being compiled for:
//
//   #include "my_header.hpp"
//   IMPSPH_SWEEP_INSTANTIATE(float, 2, MyKernel, MyEvaluator)
//
// Calling sweep(SimdPath{}, ...) without the declaration makes the compiler try to instantiate
// the AVX code with the host file's flags (a compile error, never a silent fallback).
#include <array>
#include <cstddef>

#include "impsph/cell_list.hpp"
#include "impsph/operators.hpp"
#include "impsph/pair_loop.hpp"
#include "impsph/simd_arch.hpp"

namespace impsph {

// M(xsimd type, ...) for every arch of IMPSPH_EACH_SIMD_ARCH (simd_arch.hpp).
#define IMPSPH_SIMD_ARCH_TYPE_(ID, NAME, TYPE, TEST, M, ...) M(TYPE, __VA_ARGS__)
#define IMPSPH_FOR_EACH_SIMD_ARCH(M, ...) IMPSPH_EACH_SIMD_ARCH(IMPSPH_SIMD_ARCH_TYPE_, M, __VA_ARGS__)

#define IMPSPH_SWEEP_SIGNATURE_(ARCH, REAL, DIM, KERNEL, EVAL)                                         \
  void impsph::SimdSweep::operator()<ARCH, REAL, DIM, KERNEL, EVAL>(                                    \
      ARCH, const impsph::CellList<REAL, DIM>&, const KERNEL&, const std::array<const REAL*, DIM>&, \
      const EVAL&) const;
#define IMPSPH_SWEEP_EXTERN_(ARCH, REAL, DIM, KERNEL, EVAL) extern template IMPSPH_SWEEP_SIGNATURE_(ARCH, REAL, DIM, KERNEL, EVAL)

// Declares the SIMD sweep of (kernel, evaluator) for every arch: put it in a header that the
// calling file and the impsph_add_simd_sources() file both include.
#define IMPSPH_SWEEP_DECLARE(REAL, DIM, KERNEL, EVAL) IMPSPH_FOR_EACH_SIMD_ARCH(IMPSPH_SWEEP_EXTERN_, REAL, DIM, KERNEL, EVAL)

// Defines it for the arch of this compilation (a file added with impsph_add_simd_sources()).
#ifdef IMPSPH_SIMD_ARCH
#define IMPSPH_SWEEP_INSTANTIATE(REAL, DIM, KERNEL, EVAL) template IMPSPH_SWEEP_SIGNATURE_(IMPSPH_SIMD_ARCH, REAL, DIM, KERNEL, EVAL)
#else
#define IMPSPH_SWEEP_INSTANTIATE(REAL, DIM, KERNEL, EVAL) \
  static_assert(sizeof(REAL) == 0, "IMPSPH_SWEEP_INSTANTIATE belongs in a file added with impsph_add_simd_sources()");
#endif

template <class Real, int Dim, class Kernel, class Evaluator>
void sweep(ScalarPath, const CellList<Real, Dim>& cells, const Kernel& kernel, const PositionArrays<Real, Dim>& x,
           const Evaluator& ev) {
  traverse<ScalarPolicy<Real>>(cells, kernel, x, ev);
}

template <class Real, int Dim, class Kernel, class Evaluator>
void sweep(SimdPath, const CellList<Real, Dim>& cells, const Kernel& kernel, const PositionArrays<Real, Dim>& x,
           const Evaluator& ev) {
  if (cells.n_owned() == 0) return;
  // Fewer particles than one batch: the scalar path (a window cannot fit).
  if (cells.n_total() < simd_width<Real>()) return traverse<ScalarPolicy<Real>>(cells, kernel, x, ev);
  with_simd_arch([&](auto arch) { SimdSweep{}(arch, cells, kernel, x, ev); });
}

}  // namespace impsph
