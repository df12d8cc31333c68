// The cluster list's candidate test for one arch: compiled once per arch with its flags
// (impsph_add_simd_sources in kernels/CMakeLists.txt), IMPSPH_SIMD_ARCH naming it.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include <xsimd/xsimd.hpp>

#include "cluster_scan.hpp"

namespace impsph::cluster_scan {

template <class Arch, class Real, int Dim>
struct ArchPasses {
  static std::size_t scan(const Cluster<Dim>& c, const std::array<const Real*, Dim>& xr, std::size_t jb,
                          std::size_t je, const std::array<double, Dim>& s, double* r2, std::uint32_t* box,
                          std::uint32_t* out) {
    using B = xsimd::batch<double, Arch>;
    static_assert(B::size <= padding, "the cluster's padding must cover a batch");
    // First the bounding box, in loops that vectorise: t is the distance outside [lo, hi] per axis.
    const std::size_t n = je - jb;
    for (std::size_t q = 0; q < n; ++q) r2[q] = 0;
    for (int d = 0; d < Dim; ++d) {
      const Real* xd = xr[d] + jb;
      const double sd = s[d], lo = c.lo[d], hi = c.hi[d];
      for (std::size_t q = 0; q < n; ++q) {
        const double p = double(xd[q]) + sd;
        const double t = std::max(lo - p, 0.0) + std::max(p - hi, 0.0);
        r2[q] += t * t;
      }
    }
    std::size_t m = 0;
    for (std::size_t q = 0; q < n; ++q) {
      box[m] = std::uint32_t(jb + q);
      m += r2[q] < c.reach2 ? 1 : 0;
    }
    // Near the box: a candidate only if within reach of one of the cluster's particles, all
    // tested at once in batches (no branch to mispredict; the padding is never near).
    std::size_t kept = 0;
    for (std::size_t q = 0; q < m; ++q) {
      const std::size_t j = box[q];
      std::array<B, Dim> p;
      for (int d = 0; d < Dim; ++d) p[d] = B(double(xr[d][j]) + s[d]);
      xsimd::batch_bool<double, Arch> within(false);
      for (std::size_t i = 0; i < c.len; i += B::size) {
        B q2(0.0);
        for (int d = 0; d < Dim; ++d) {
          const B t = B::load_unaligned(c.x[d] + i) - p[d];
          q2 += t * t;
        }
        within = within || (q2 < B(c.reach2));
      }
      out[kept] = std::uint32_t(j);
      kept += xsimd::any(within) ? 1 : 0;
    }
    return kept;
  }

  static constexpr Passes<Real, Dim> table{&scan};
};

template <class Real, int Dim, class Arch>
const Passes<Real, Dim>& passes_for(Arch) {
  return ArchPasses<Arch, Real, Dim>::table;
}
template const Passes<float, 2>& passes_for<float, 2>(IMPSPH_SIMD_ARCH);
template const Passes<float, 3>& passes_for<float, 3>(IMPSPH_SIMD_ARCH);
template const Passes<double, 2>& passes_for<double, 2>(IMPSPH_SIMD_ARCH);
template const Passes<double, 3>& passes_for<double, 3>(IMPSPH_SIMD_ARCH);

}  // namespace impsph::cluster_scan
