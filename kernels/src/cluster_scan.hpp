#pragma once
// The cluster list's candidate test (CellList::fill_cluster_list), compiled once per SIMD arch
// like the sweeps (cluster_scan.cpp through impsph_add_simd_sources) and picked at run time by the
// arch the sweeps use. Every arch takes the same decisions: the same double arithmetic, nothing
// fused, so the list does not depend on the arch.
#include <array>
#include <cstddef>
#include <cstdint>

#include "impsph/simd_arch.hpp"

namespace impsph::cluster_scan {

// After each axis of a cluster's positions: infinities for a whole batch of the widest arch.
inline constexpr std::size_t padding = 8;

template <int Dim>
struct Cluster {
  std::array<const double*, Dim> x;  // its particles' positions: len of them, then `padding` infinities
  std::size_t len;
  std::array<double, Dim> lo, hi;  // their bounding box
  double reach2;
};

template <class Real, int Dim>
struct Passes {
  // The candidates j in [jb, je), at xr[d][j] + s[d], within reach of one of the cluster's
  // particles, appended to out in index order; returns how many. r2 and box: scratch of je - jb.
  std::size_t (*scan)(const Cluster<Dim>& c, const std::array<const Real*, Dim>& xr, std::size_t jb, std::size_t je,
                      const std::array<double, Dim>& s, double* r2, std::uint32_t* box, std::uint32_t* out);
};

// One arch's table (cluster_scan.cpp, compiled for that arch).
template <class Real, int Dim, class Arch>
const Passes<Real, Dim>& passes_for(Arch);

// The table for the arch the sweeps dispatch to now.
template <class Real, int Dim>
const Passes<Real, Dim>& passes() {
  return with_simd_arch([](auto arch) -> const Passes<Real, Dim>& { return passes_for<Real, Dim>(arch); });
}

}  // namespace impsph::cluster_scan
