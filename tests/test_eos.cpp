// The linear EOS: compression energy and the energy-consistent mid-point pressure of the new IMP.
#include <cmath>
#include <limits>
#include <vector>

#include <xsimd/xsimd.hpp>

#include <gtest/gtest.h>

#include "model/eos.hpp"
#include "model/midpoint.hpp"

namespace impsph {
namespace {

long double ec_ref(long double rho, long double c0, long double rho0) {
  return c0 * c0 * (std::log(rho / rho0) + rho0 / rho - 1.0L);
}

TEST(LinearEos, PressureAndEnergyZeroAtReference) {
  const LinearEos<double> eos{10.0, 1.0};
  EXPECT_EQ(eos.pressure(1.0), 0.0);
  EXPECT_EQ(eos.specific_energy(1.0), 0.0);
}

// e_c is int p/rho^2: its derivative must be p/rho^2. Central differences with step 1e-5 rho
// have a truncation error ~ 1e-10 relative; 1e-7 is well above that and rounding.
TEST(LinearEos, EnergyDerivativeIsPressureOverRhoSquared) {
  const LinearEos<double> eos{10.0, 1.0};
  for (double rho : {0.5, 0.9, 0.999, 1.001, 1.2, 2.0}) {
    const double s = 1e-5 * rho;
    const double fd = (eos.specific_energy(rho + s) - eos.specific_energy(rho - s)) / (2 * s);
    EXPECT_NEAR(fd, eos.pressure(rho) / (rho * rho), 1e-7 * std::fabs(fd) + 1e-12) << rho;
  }
}

// Both branches of e_c against a long-double reference across the series switch |y| = 1e-2.
// The reference itself cancels like y^2 only in long double (eps 1e-19, ~1e-15 relative at
// y = 1e-2); the double series/log1p are good to a few eps, so 1e-13 relative is a real test.
TEST(LinearEos, EnergyBranchesMeetAtTheSwitch) {
  const LinearEos<double> eos{1.0, 1.0};
  for (double y : {3e-3, 9.99e-3, 1e-2 - 1e-15, 1e-2, 1e-2 + 1e-15, 1.01e-2, 5e-2, -5e-3, -1e-2, -1.01e-2}) {
    const double rho = 1 + y;
    const double e = eos.specific_energy(rho);
    EXPECT_NEAR(e, double(ec_ref(rho, 1, 1)), 1e-13 * std::fabs(e)) << y;
  }
}

// g(x) = (1 + x) log1p(x) / x on a log scan from 1e-12 to 0.5 (both signs), against long double.
// A naive log(b/a) / (b - a) loses ~ eps / x; the switch to the series at |x| = 1e-2 must keep
// the relative error at a few eps everywhere: 8 eps for double, 8 eps for float.
template <class Real>
void scan_quotient() {
  const long double eps = std::numeric_limits<Real>::epsilon();
  long double worst = 0;
  for (int k = 0; k <= 400; ++k) {
    const long double mag = std::pow(10.0L, -12.0L + 11.7L * k / 400.0L);
    for (int sign : {1, -1}) {
      const Real x = Real(sign * mag);
      if (x == Real(0)) continue;
      const long double xl = x;
      const long double ref = (1.0L + xl) * std::log1p(xl) / xl;
      const long double got = LinearEos<Real>::quotient_factor(x);
      worst = std::max(worst, std::fabs(got - ref) / ref);
    }
  }
  EXPECT_LE(worst, 8 * eps);
}

TEST(EnergyConsistentPressure, QuotientAccurateEverywhereDouble) { scan_quotient<double>(); }
TEST(EnergyConsistentPressure, QuotientAccurateEverywhereFloat) { scan_quotient<float>(); }

// The IMP evaluates the rules on SIMD batches: lane by lane they must agree with the scalar
// evaluation to a few eps (xsimd's log1p may differ from libm's by an ulp or two), with lanes on
// both sides of the series switch mixed within one batch.
template <class Real>
void batch_matches_scalar() {
  using B = xsimd::batch<Real>;
  const LinearEos<Real> eos{Real(10), Real(1)};
  std::vector<Real> a, b;
  for (int k = 0; k < 64; ++k) {
    a.push_back(Real(1) + Real(0.003) * Real(k % 7 - 3));
    b.push_back(a.back() * (Real(1) + Real(std::pow(10.0, -6.0 + 5.5 * (k % 13) / 12.0)) * Real(k % 2 ? 1 : -1)));
  }
  for (std::size_t i = 0; i + B::size <= a.size(); i += B::size) {
    const B ra = B::load_unaligned(a.data() + i), rb = B::load_unaligned(b.data() + i);
    alignas(64) Real p[B::size], rm[B::size];
    GeometricMidpoint::pressure(eos, ra, rb).store_unaligned(p);
    GeometricMidpoint::density(ra, rb).store_unaligned(rm);
    for (std::size_t l = 0; l < B::size; ++l) {
      const Real ps = GeometricMidpoint::pressure(eos, a[i + l], b[i + l]);
      EXPECT_NEAR(p[l], ps, 8 * std::numeric_limits<Real>::epsilon() * eos.c0 * eos.c0) << i + l;
      EXPECT_EQ(rm[l], GeometricMidpoint::density(a[i + l], b[i + l]));
    }
  }
}

TEST(EnergyConsistentPressure, BatchesMatchScalarsDouble) { batch_matches_scalar<double>(); }
TEST(EnergyConsistentPressure, BatchesMatchScalarsFloat) { batch_matches_scalar<float>(); }

TEST(EnergyConsistentPressure, BranchesMeetSmoothly) {
  // Just below and above the switch the two formulas agree to rounding.
  const double below = LinearEos<double>::quotient_factor(std::nextafter(1e-2, 0.0));
  const double above = LinearEos<double>::quotient_factor(1e-2);
  EXPECT_NEAR(below, above, 4 * std::numeric_limits<double>::epsilon());
  const float bf = LinearEos<float>::quotient_factor(std::nextafter(1e-2f, 0.0f));
  const float af = LinearEos<float>::quotient_factor(1e-2f);
  EXPECT_NEAR(bf, af, 4 * std::numeric_limits<float>::epsilon());
}

TEST(EnergyConsistentPressure, LimitIsTheEosPressure) {
  const LinearEos<double> eos{10.0, 1.0};
  for (double rho : {0.97, 1.0, 1.03}) {
    EXPECT_DOUBLE_EQ(eos.energy_consistent_pressure(rho, rho), eos.pressure(rho));
    // Approaching the limit from either side is continuous at the scale of dp/drho = c0^2.
    const double d = 1e-9;
    EXPECT_NEAR(eos.energy_consistent_pressure(rho, rho + d), eos.pressure(rho), 100 * 1e-9);
    EXPECT_NEAR(eos.energy_consistent_pressure(rho, rho - d), eos.pressure(rho), 100 * 1e-9);
  }
}

// The defining quotient rho_a rho_b (e_c(b) - e_c(a)) / (b - a), evaluated in long double where
// it is well conditioned (|b - a| / a >= 1e-3: cancellation costs at most 1e3 long-double eps).
TEST(EnergyConsistentPressure, AgreesWithTheDefiningQuotient) {
  const double c0 = 10, rho0 = 1;
  const LinearEos<double> eos{c0, rho0};
  for (double a : {0.95, 1.0, 1.04})
    for (double b : {0.9, 0.99, 1.002, 1.05, 1.3}) {
      if (std::fabs(b - a) < 1e-3 * a) continue;
      const long double q = (long double)a * b * (ec_ref(b, c0, rho0) - ec_ref(a, c0, rho0)) / ((long double)b - a);
      EXPECT_NEAR(eos.energy_consistent_pressure(a, b), double(q), 1e-12 * c0 * c0 * rho0) << a << " " << b;
    }
}

// The identity the new IMP rests on, per particle: e_c(b) - e_c(a) = p_mid (b - a) / rho_mid^2
// with rho_mid^2 = a b. Checked to rounding relative to the compression energy change.
TEST(MidpointRules, GeometricRuleMatchesTheEnergyChange) {
  const LinearEos<double> eos{10.0, 1.0};
  for (double a : {0.98, 1.0, 1.01})
    for (double b : {0.97, 0.9999, 1.00001, 1.02}) {
      const double rm = GeometricMidpoint::density(a, b);
      const double pm = GeometricMidpoint::pressure(eos, a, b);
      const double de = eos.specific_energy(b) - eos.specific_energy(a);
      EXPECT_NEAR(pm * (b - a) / (rm * rm), de, 1e-12 * eos.c0 * eos.c0 * std::fabs(b - a)) << a << " " << b;
    }
}

TEST(MidpointRules, ArithmeticRuleIsTheEosAtTheMean) {
  const LinearEos<double> eos{10.0, 1.0};
  EXPECT_DOUBLE_EQ(ArithmeticMidpoint::density(1.0, 1.2), 1.1);
  EXPECT_DOUBLE_EQ(ArithmeticMidpoint::pressure(eos, 1.0, 1.2), eos.pressure(1.1));
  EXPECT_TRUE(ArithmeticMidpoint::defined(1.0, -0.5));   // rho_mid = 0.25 > 0
  EXPECT_FALSE(GeometricMidpoint::defined(1.0, -0.5));   // sqrt of a negative
  EXPECT_FALSE(ArithmeticMidpoint::defined(1.0, -1.5));
  EXPECT_DOUBLE_EQ(GeometricMidpoint::density(1.0, 4.0), 2.0);
}

}  // namespace
}  // namespace impsph
