// The equations of state (linear, Tait): compression energy and the energy-consistent mid-point
// pressure of the new IMP, their branches and limits, in double and float, on scalars and batches.
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <xsimd/xsimd.hpp>

#include <gtest/gtest.h>

#include "impsph/operators.hpp"
#include "integrators/imp_passes.hpp"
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

// The largest relative error of got(x) against the long-double ref(x) on a log scan of |x| from
// 1e-12 to 0.5, both signs, x a Real.
template <class Real, class Got, class Ref>
long double worst_on_scan(const Got& got, const Ref& ref) {
  long double worst = 0;
  for (int k = 0; k <= 400; ++k) {
    const long double mag = std::pow(10.0L, -12.0L + 11.7L * k / 400.0L);
    for (int sign : {1, -1}) {
      const Real x = Real(sign * mag);
      if (x == Real(0)) continue;
      const long double r = ref((long double)x);
      worst = std::max(worst, std::fabs((long double)got(x) - r) / r);
    }
  }
  return worst;
}

// g(x) = (1 + x) log1p(x) / x on the scan, against long double. A naive log(b/a) / (b - a) loses
// ~ eps / x; the switch to the series at |x| = 1e-2 must keep the relative error at a few eps
// everywhere: 8 eps for double, 8 eps for float.
template <class Real>
void scan_quotient() {
  const long double worst = worst_on_scan<Real>([](Real x) { return LinearEos<Real>::quotient_factor(x); },
                                                [](long double x) { return (1.0L + x) * std::log1p(x) / x; });
  EXPECT_LE(worst, 8 * (long double)std::numeric_limits<Real>::epsilon());
}

TEST(EnergyConsistentPressure, QuotientAccurateEverywhereDouble) { scan_quotient<double>(); }
TEST(EnergyConsistentPressure, QuotientAccurateEverywhereFloat) { scan_quotient<float>(); }

// The IMP evaluates the rules on SIMD batches: lane by lane they must agree with the scalar
// evaluation to a few eps (xsimd's log1p and expm1 may differ from libm's by an ulp or two), with
// lanes on both sides of the series switch mixed within one batch. The pressure scale of both
// EOS is rho0 c0^2 (p changes by c0^2 drho).
template <class Eos>
void batch_matches_scalar(const Eos& eos) {
  using Real = decltype(eos.c0);
  using B = xsimd::batch<Real>;
  std::vector<Real> a, b;
  for (int k = 0; k < 64; ++k) {
    a.push_back(Real(1) + Real(0.003) * Real(k % 7 - 3));
    b.push_back(a.back() * (Real(1) + Real(std::pow(10.0, -6.0 + 5.5 * (k % 13) / 12.0)) * Real(k % 2 ? 1 : -1)));
  }
  for (std::size_t i = 0; i + B::size <= a.size(); i += B::size) {
    const B ra = B::load_unaligned(a.data() + i), rb = B::load_unaligned(b.data() + i);
    alignas(64) Real p[B::size], rm[B::size], pa[B::size];
    GeometricMidpoint::pressure(eos, ra, rb).store_unaligned(p);
    GeometricMidpoint::density(ra, rb).store_unaligned(rm);
    ArithmeticMidpoint::pressure(eos, ra, rb).store_unaligned(pa);
    const Real scale = 8 * std::numeric_limits<Real>::epsilon() * eos.c0 * eos.c0 * eos.rho0;
    for (std::size_t l = 0; l < B::size; ++l) {
      EXPECT_NEAR(p[l], GeometricMidpoint::pressure(eos, a[i + l], b[i + l]), scale) << i + l;
      EXPECT_NEAR(pa[l], ArithmeticMidpoint::pressure(eos, a[i + l], b[i + l]), scale) << i + l;
      EXPECT_EQ(rm[l], GeometricMidpoint::density(a[i + l], b[i + l]));
    }
  }
}

TEST(EnergyConsistentPressure, BatchesMatchScalarsDouble) {
  batch_matches_scalar(LinearEos<double>{10.0, 1.0});
  batch_matches_scalar(TaitEos<double>{10.0, 1.0, 7.0});
}
TEST(EnergyConsistentPressure, BatchesMatchScalarsFloat) {
  batch_matches_scalar(LinearEos<float>{10.0f, 1.0f});
  batch_matches_scalar(TaitEos<float>{10.0f, 1.0f, 7.0f});
}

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
template <class Eos>
void expect_energy_identity(const Eos& eos) {
  for (double a : {0.98, 1.0, 1.01})
    for (double b : {0.97, 0.9999, 1.00001, 1.02}) {
      const double rm = GeometricMidpoint::density(a, b);
      const double pm = GeometricMidpoint::pressure(eos, a, b);
      const double de = eos.specific_energy(b) - eos.specific_energy(a);
      EXPECT_NEAR(pm * (b - a) / (rm * rm), de, 1e-12 * eos.c0 * eos.c0 * std::fabs(b - a)) << a << " " << b;
    }
}

TEST(MidpointRules, GeometricRuleMatchesTheEnergyChange) { expect_energy_identity(LinearEos<double>{10.0, 1.0}); }

TEST(MidpointRules, ArithmeticRuleIsTheEosAtTheMean) {
  const LinearEos<double> eos{10.0, 1.0};
  EXPECT_DOUBLE_EQ(ArithmeticMidpoint::density(1.0, 1.2), 1.1);
  EXPECT_DOUBLE_EQ(ArithmeticMidpoint::pressure(eos, 1.0, 1.2), eos.pressure(1.1));
  EXPECT_TRUE(ArithmeticMidpoint::defined(1.0, -0.5));   // rho_mid = 0.25 > 0
  EXPECT_FALSE(GeometricMidpoint::defined(1.0, -0.5));   // sqrt of a negative
  EXPECT_FALSE(ArithmeticMidpoint::defined(1.0, -1.5));
  EXPECT_DOUBLE_EQ(GeometricMidpoint::density(1.0, 4.0), 2.0);
}

// ---- Tait: p = B ((rho/rho0)^gamma - 1), B = rho0 c0^2 / gamma ----

// e_c = (B/rho0) ((r^m - 1)/m + 1/r - 1), m = gamma - 1, r = rho/rho0 = 1 + y, in long double.
// The closed form cancels O(1) terms down to ~y^2/2, so it is a reference (to 1e-19 / y^2, at most
// 1.2e-16 relative) only for |y| >= 3e-2; below, the binomial series sum_{k>=2} (C(m,k)/m +
// (-1)^k) y^k (k = 1 cancels exactly), summed to k = 40 (remainder < 1e-40).
long double tait_ec_ref(long double rho, long double c0, long double rho0, long double gamma) {
  const long double r = rho / rho0, m = gamma - 1, y = r - 1;
  if (std::fabs(y) >= 3e-2L) return c0 * c0 / gamma * ((std::pow(r, m) - 1) / m + 1 / r - 1);
  long double sum = 0, binom_over_m = 1, yk = y;  // C(m, k) / m and y^k at k = 1
  for (int k = 2; k <= 40; ++k) {
    binom_over_m *= (m - (k - 1)) / k;
    yk *= y;
    sum += (binom_over_m + (k % 2 == 0 ? 1 : -1)) * yk;
  }
  return c0 * c0 / gamma * sum;
}

// g(x) = (1 + x) ((1 + x)^m - 1) / (m x) in long double, where the product form has no cancellation.
long double tait_g_ref(long double x, long double gamma) {
  const long double m = gamma - 1;
  return (1 + x) * std::expm1(m * std::log1p(x)) / (m * x);
}

TEST(TaitEos, PressureEnergyAndDensityAtReference) {
  const TaitEos<double> eos{10.0, 1.0, 7.0};
  EXPECT_EQ(eos.pressure(1.0), 0.0);
  EXPECT_EQ(eos.specific_energy(1.0), 0.0);
  EXPECT_EQ(eos.density(0.0), 1.0);
  EXPECT_DOUBLE_EQ(eos.bulk_modulus(), 100.0 / 7.0);
  // Its sound speed at rho0 is c0: dp/drho = B gamma / rho0 = c0^2 (central difference, 1e-8).
  const double s = 1e-5;
  EXPECT_NEAR((eos.pressure(1 + s) - eos.pressure(1 - s)) / (2 * s), 100.0, 1e-6 * 100.0);
  // The pressure is accurate to rounding near rho0 too (expm1/log1p): against the binomial sum
  // (1 + y)^7 - 1 = sum_k C(7, k) y^k in long double (y = rho - 1 exact), to 8 eps relative.
  for (double rho : {0.5, 0.99, 1.0 - 1e-9, 1.0 + 1e-9, 1.01, 1.5}) {
    const long double y = (long double)rho - 1;
    long double ref = 0, binom = 1, yk = 1;
    for (int k = 1; k <= 7; ++k) {
      binom = binom * (8 - k) / k;
      yk *= y;
      ref += binom * yk;
    }
    ref *= 100.0L / 7;
    EXPECT_NEAR(eos.pressure(rho), double(ref), 8 * 1.1e-16 * std::fabs(double(ref))) << rho;
  }
  // The density is its inverse; p <= -B (a tension beyond the bulk modulus) has none.
  for (double rho : {0.6, 0.999, 1.0, 1.002, 1.3}) EXPECT_NEAR(eos.density(eos.pressure(rho)), rho, 4e-16 * rho) << rho;
  EXPECT_FALSE(eos.density(-eos.bulk_modulus()) > 0);
  EXPECT_TRUE(std::isnan(eos.density(-2 * eos.bulk_modulus())));
}

// gamma -> 1 is the linear EOS (p = c0^2 (rho - rho0), the same compression energy and mid-point
// pressure) to O(gamma - 1) = 1e-7: a check of every Tait formula against an independent one.
TEST(TaitEos, TendsToTheLinearEosAsGammaTendsToOne) {
  const double c0 = 10, eps = 1e-7;
  const TaitEos<double> tait{c0, 1.0, 1 + eps};
  const LinearEos<double> linear{c0, 1.0};
  for (double a : {0.9, 1.0, 1.05})
    for (double b : {0.93, 1.0 + 1e-6, 1.2}) {
      const double scale = c0 * c0 * std::fabs(b - 1) + 1e-300;
      EXPECT_NEAR(tait.pressure(b), linear.pressure(b), 10 * eps * scale) << b;
      EXPECT_NEAR(tait.specific_energy(b), linear.specific_energy(b), 10 * eps * linear.specific_energy(b) + 1e-300) << b;
      EXPECT_NEAR(tait.energy_consistent_pressure(a, b), linear.energy_consistent_pressure(a, b), 10 * eps * c0 * c0)
          << a << " " << b;
    }
}

// e_c is int p/rho^2: its derivative must be p/rho^2. Central differences with step s = 1e-6 rho
// have a truncation error s^2 |(p/rho^2)''| / 6 <= 1e-12 gamma^3 / 6 relative (1.4e-9 at gamma
// 20) and a rounding error ~eps e_c / (s p/rho^2) ~ 1e-10; 1e-7 is well above both.
TEST(TaitEos, EnergyDerivativeIsPressureOverRhoSquared) {
  for (double gamma : {1.4, 7.0, 20.0}) {
    const TaitEos<double> eos{10.0, 1.0, gamma};
    for (double rho : {0.5, 0.9, 0.999, 1.001, 1.2, 2.0}) {
      const double s = 1e-6 * rho;
      const double fd = (eos.specific_energy(rho + s) - eos.specific_energy(rho - s)) / (2 * s);
      EXPECT_NEAR(fd, eos.pressure(rho) / (rho * rho), 1e-7 * std::fabs(fd) + 1e-12) << gamma << " " << rho;
    }
  }
}

// e_c against the long-double reference on both sides of the switches of psi (|m L| = 1 and
// |L| = 1, L = ln(rho/rho0)) and below them: the double evaluation cancels nothing, so 1e-14
// relative (50 eps) is a real test (a naive closed form in double loses eps / y^2: 1e-8 at 1e-4).
TEST(TaitEos, EnergyBranchesMeetAtTheSwitches) {
  for (double gamma : {1.4, 7.0, 20.0}) {
    const double m = gamma - 1;
    const TaitEos<double> eos{1.0, 1.0, gamma};
    std::vector<double> logs = {1e-4, -1e-4, 3e-2, -3e-2, 0.7, -0.7, 1.0, -1.0, 1.3, -1.3};
    for (double L : {1 / m, -1 / m})
      for (double f : {1 - 1e-13, 1.0, 1 + 1e-13}) logs.push_back(L * f);
    for (double L : logs) {
      const double rho = std::exp(L);
      const double e = eos.specific_energy(rho);
      EXPECT_NEAR(e, double(tait_ec_ref(rho, 1, 1, gamma)), 1e-14 * e) << gamma << " " << L;
    }
  }
}

// g(x) = 1 + excess_factor(x) on the scan against long double: a naive (e_c(b) - e_c(a)) / (b - a)
// loses ~eps / x; the series below the switch and the expm1/log1p product above keep the
// relative error at a few eps: 8 eps, double and float.
template <class Real>
void tait_scan(double gamma) {
  const TaitEos<Real> eos{Real(10), Real(1), Real(gamma)};
  const long double worst = worst_on_scan<Real>([&](Real x) { return 1.0L + (long double)eos.excess_factor(x); },
                                                [&](long double x) { return tait_g_ref(x, (long double)Real(gamma)); });
  EXPECT_LE(worst, 8 * (long double)std::numeric_limits<Real>::epsilon()) << gamma;
}

TEST(TaitEos, QuotientAccurateEverywhereDouble) {
  for (double gamma : {1.4, 7.0, 20.0}) tait_scan<double>(gamma);
}
TEST(TaitEos, QuotientAccurateEverywhereFloat) {
  for (double gamma : {1.4, 7.0, 20.0}) tait_scan<float>(gamma);
}

// Just below and above the series switch the two formulas agree to rounding in g = 1 + excess
// (4 eps), as the scan's 8 eps relative to the reference implies on both sides.
template <class Real>
void tait_branches_meet(double gamma) {
  const TaitEos<Real> eos{Real(10), Real(1), Real(gamma)};
  const Real eps = std::numeric_limits<Real>::epsilon();
  for (Real sign : {Real(1), Real(-1)}) {
    const Real at = sign * eos.series_below();
    const Real below = eos.excess_factor(std::nextafter(at, Real(0))), above = eos.excess_factor(at);
    EXPECT_NEAR(below, above, 4 * eps) << gamma << " " << at;
  }
}

TEST(TaitEos, BranchesMeetSmoothly) {
  for (double gamma : {1.4, 7.0, 20.0}) {
    tait_branches_meet<double>(gamma);
    tait_branches_meet<float>(gamma);
  }
}

// p_mid(rho, rho) is p(rho) exactly (the excess is 0 at x = 0), and the limit is continuous at
// the scale dp/drho = c0^2 r^(gamma - 1); in float as well at float's scale.
template <class Real>
void tait_limit() {
  const TaitEos<Real> eos{Real(10), Real(1), Real(7)};
  const Real eps = std::numeric_limits<Real>::epsilon();
  for (Real rho : {Real(0.97), Real(1), Real(1.03)}) {
    EXPECT_EQ(eos.energy_consistent_pressure(rho, rho), eos.pressure(rho));
    const Real d = Real(1e-4) * rho;  // p_mid ~ p(a) + dp/drho d / 2: within c0^2 d of p(a)
    for (Real b : {rho + d, rho - d, std::nextafter(rho, Real(2)), std::nextafter(rho, Real(0))})
      EXPECT_NEAR(eos.energy_consistent_pressure(rho, b), eos.pressure(rho),
                  Real(1.3) * Real(100) * std::fabs(b - rho) + 8 * eps * Real(100))
          << rho << " " << b;
  }
}

TEST(TaitEos, LimitIsTheEosPressure) {
  tait_limit<double>();
  tait_limit<float>();
}

// The defining quotient rho_a rho_b (e_c(b) - e_c(a)) / (b - a), in long double where it is well
// conditioned (|b - a| / a >= 1e-3: cancellation costs at most 1e3 long-double eps).
TEST(TaitEos, AgreesWithTheDefiningQuotient) {
  const double c0 = 10, rho0 = 1;
  for (double gamma : {1.4, 7.0}) {
    const TaitEos<double> eos{c0, rho0, gamma};
    for (double a : {0.95, 1.0, 1.04})
      for (double b : {0.9, 0.99, 1.002, 1.05, 1.3}) {
        if (std::fabs(b - a) < 1e-3 * a) continue;
        const long double q = (long double)a * b * (tait_ec_ref(b, c0, rho0, gamma) - tait_ec_ref(a, c0, rho0, gamma)) /
                              ((long double)b - a);
        EXPECT_NEAR(eos.energy_consistent_pressure(a, b), double(q), 1e-12 * c0 * c0 * rho0) << a << " " << b;
      }
  }
}

// The new IMP's identity per particle (as for the linear EOS above).
TEST(TaitEos, GeometricRuleMatchesTheEnergyChange) {
  for (double gamma : {1.4, 7.0, 20.0}) expect_energy_identity(TaitEos<double>{10.0, 1.0, gamma});
}

// The IMP's mid-state pass is compiled per SIMD arch; every arch must give the portable
// build's bits (the golden tables rest on it), here also where the golden runs do not go: the
// Tait EOS, and density changes beyond the series' 1e-2 where log1p is evaluated. n is no
// multiple of any batch, so the wide batches, the narrow ones and the scalar tail all run. A
// fused multiply-add anywhere in the wide path (AVX2's log1p, say) fails it.
template <class Real, class Eos, class Rule>
void mid_state_bits_match_on_every_arch(const Eos& eos) {
  constexpr int Dim = 2;
  const std::size_t n = 1000 + 13;
  std::mt19937 gen(11);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::vector<Real> x[Dim], u[Dim], a[Dim], rho(n), m(n), d(n);
  for (int k = 0; k < Dim; ++k)
    for (auto* v : {&x[k], &u[k], &a[k]}) {
      v->resize(n);
      for (auto& e : *v) e = Real(uni(gen));
    }
  const Real dt = Real(0.01);
  for (std::size_t i = 0; i < n; ++i) {
    rho[i] = Real(1.0 + 0.05 * uni(gen));
    m[i] = Real(1e-4 * (1.5 + uni(gen)));
    d[i] = Real(rho[i] * 0.05 * uni(gen) / dt);  // |rho_n+1 / rho_n - 1| up to 5e-2
  }
  using Out = std::array<std::vector<Real>, 2 * Dim + 3>;
  const auto run = [&](const std::string& arch) {
    set_simd_arch(arch);
    Out o;
    for (auto& v : o) v.assign(n, Real(0));
    imp_passes::MidFields<Real, Dim> f{{x[0].data(), x[1].data()}, {u[0].data(), u[1].data()},
                                       {a[0].data(), a[1].data()}, rho.data(), m.data(), d.data(),
                                       {o[0].data(), o[1].data()}, {o[2].data(), o[3].data()},
                                       o[4].data(), o[5].data(), o[6].data()};
    const auto& pass = imp_passes::mid_state_pass<Real, Dim, Eos, Rule>();
    EXPECT_EQ(pass.mid_state(f, eos, dt, n), 0) << arch;
    return o;
  };
  const Out portable = run(available_simd_archs().back());
  for (const auto& arch : available_simd_archs()) {
    const Out o = run(arch);
    for (std::size_t k = 0; k < o.size(); ++k)
      EXPECT_EQ(std::memcmp(o[k].data(), portable[k].data(), n * sizeof(Real)), 0) << arch << ", field " << k;
  }
  set_simd_arch("best");
}

TEST(MidStatePass, EveryArchGivesThePortableBits) {
  mid_state_bits_match_on_every_arch<float, LinearEos<float>, GeometricMidpoint>(LinearEos<float>{10.0f, 1.0f});
  mid_state_bits_match_on_every_arch<double, LinearEos<double>, GeometricMidpoint>(LinearEos<double>{10.0, 1.0});
  mid_state_bits_match_on_every_arch<float, TaitEos<float>, GeometricMidpoint>(TaitEos<float>{10.0f, 1.0f, 7.0f});
  mid_state_bits_match_on_every_arch<double, TaitEos<double>, GeometricMidpoint>(TaitEos<double>{10.0, 1.0, 7.0});
  mid_state_bits_match_on_every_arch<double, TaitEos<double>, ArithmeticMidpoint>(TaitEos<double>{10.0, 1.0, 7.0});
}

}  // namespace
}  // namespace impsph
