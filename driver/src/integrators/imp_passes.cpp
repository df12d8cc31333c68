// The IMP's passes for one arch: compiled once per arch with its flags (impsph_add_simd_sources
// in driver/CMakeLists.txt), IMPSPH_SIMD_ARCH naming it. Plain loops over one chunk, axis by
// axis, which the compiler vectorises for that arch.
#include <cmath>
#include <cstddef>

#include <xsimd/xsimd.hpp>

#include "impsph/reduce.hpp"
#include "integrators/imp_passes.hpp"
#include "model/rates.hpp"

namespace impsph::imp_passes {

template <class Arch, class Real, int Dim>
struct ArchPasses {
  static void residual_terms(const ResidualFields<Real, Dim>& f, double wa, double wd, std::size_t i0, std::size_t i1,
                             double* s) {
    const std::size_t len = i1 - i0;
    const Real *const div = f.div + i0, *const rho = f.rho_mid + i0, *const vol = f.vol + i0;
    const Real *const p = f.p_mid + i0, *const m = f.m + i0, *const d = f.d + i0;
    Real *const d_star = f.d_star + i0, *const resid = f.resid + i0;
    // grad p . u, the squared residual and u . (a* - a), each summed over the axes in axis order.
    double gu[reduction_chunk], r2[reduction_chunk], ua[reduction_chunk], t[4][reduction_chunk];
    for (std::size_t q = 0; q < len; ++q) gu[q] = r2[q] = ua[q] = 0.0;
    for (int k = 0; k < Dim; ++k) {
      const Real *const g = f.grad[k] + i0, *const a = f.a[k] + i0, *const u = f.u_mid[k] + i0;
      Real* const a_star = f.a_star[k] + i0;
      for (std::size_t q = 0; q < len; ++q) a_star[q] = rates::acceleration(g[q], rho[q]);
      for (std::size_t q = 0; q < len; ++q) {
        const double da = double(a_star[q]) - double(a[q]);
        gu[q] += double(g[q]) * double(u[q]);
        r2[q] += wa * wa * da * da;
        ua[q] += double(u[q]) * da;
      }
    }
    for (std::size_t q = 0; q < len; ++q) d_star[q] = rates::density_rate(div[q], rho[q]);
    for (std::size_t q = 0; q < len; ++q) {
      const double dd = double(d_star[q]) - double(d[q]);
      const Real r = Real(std::sqrt(r2[q] + wd * wd * dd * dd));
      resid[q] = r;
      const double rm = double(rho[q]);
      t[0][q] = rates::kinetic_power(gu[q], double(vol[q]));
      t[1][q] = rates::compression_power(double(div[q]), double(vol[q]), double(p[q]));
      t[2][q] = double(m[q]) * (std::fabs(ua[q]) + std::fabs(double(p[q]) / (rm * rm) * dd));
      t[3][q] = std::isfinite(r) ? 0.0 : 1.0;
    }
    for (std::size_t q = 0; q < len; ++q)
      for (int k = 0; k < 4; ++k) s[k] += t[k][q];
  }

  static constexpr Passes<Real, Dim> table{&residual_terms};
};

template <class Real, int Dim, class Arch>
const Passes<Real, Dim>& passes_for(Arch) {
  return ArchPasses<Arch, Real, Dim>::table;
}
template const Passes<float, 2>& passes_for<float, 2>(IMPSPH_SIMD_ARCH);
template const Passes<float, 3>& passes_for<float, 3>(IMPSPH_SIMD_ARCH);
template const Passes<double, 2>& passes_for<double, 2>(IMPSPH_SIMD_ARCH);
template const Passes<double, 3>& passes_for<double, 3>(IMPSPH_SIMD_ARCH);

}  // namespace impsph::imp_passes
