// The integrators on the normal impact: energy conservation of the new IMP, drift of the old,
// CFL 10, momentum, mirror symmetry, the neighbour structure, 3D and float.
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "model/eos.hpp"
#include "run_support.hpp"

namespace impsph {
namespace {

using test::RunStats;
using test::tight;
template <class Real, int Dim>
using ImpactRun = test::TestRun<Real, Dim>;

class ByEos : public ::testing::TestWithParam<std::string> {
 protected:
  RunConfig tight_with_eos(const std::string& scheme) const {
    RunConfig c = tight(scheme);
    c.model.eos = GetParam();
    return c;
  }
};

// New IMP, CFL 1, converged to 1e-13: the state energy is conserved to the fixed-point residual
// and rounding (~1e-13 per step over 30 steps; measured 7.7e-14 linear, 2.5e-13 tait), so 1e-10
// over the run has ample margin, while being four orders of magnitude below what the old rule
// gives (next test). Either EOS: the rule only needs its energy-consistent pressure.
TEST_P(ByEos, NewImpConservesStateEnergyAtCfl1) {
  ImpactRun<double, 2> run(tight_with_eos("imp-geometric"));
  const RunStats st = run.advance(30);
  EXPECT_EQ(st.unconverged, 0);
  EXPECT_LT(st.max_state_drift, 1e-10);
  EXPECT_LT(st.max_state_vs_int, 1e-10);  // E tracks E_int
}

// Old IMP under the same settings: the integrated energy is still conserved (skew-adjointness)
// but the state energy departs from it by the mid-point rule's inconsistency, O(dt^2) per step.
TEST_P(ByEos, OldImpStateEnergyDepartsFromIntegrated) {
  ImpactRun<double, 2> geo(tight_with_eos("imp-geometric"));
  ImpactRun<double, 2> ari(tight_with_eos("imp-arithmetic"));
  const RunStats g = geo.advance(30), a = ari.advance(30);
  EXPECT_EQ(a.unconverged, 0);
  EXPECT_GT(a.max_state_vs_int, 1e-4);  // measured 7.6e-3 (linear), 4.4e-3 (tait)
  EXPECT_GT(a.max_state_vs_int, 1e5 * g.max_state_vs_int);
  // Its integrated energy is still flat: E_int - E_0 is pure rounding.
  const Ledger& l = ari.loop->ledger;
  EXPECT_LT(std::fabs(l.integrated() - l.E0) / l.E0, 1e-12);
}

// Every EOS of the registry.
INSTANTIATE_TEST_SUITE_P(Eos, ByEos, ::testing::ValuesIn(impsph::eos_names(impsph::Equations{})),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

// The paper's setting: CFL 10, 1600 relaxed iterations from alpha = 0.99. Relaxation only gets
// residuals to ~1e-3 there, yet the new rule keeps the state energy within ~3e-4 (docs/solver.md);
// 2e-3 bounds it with margin while the old rule's drift is ~100x larger.
TEST(ImpGeometric, BoundedDriftAtCfl10) {
  RunConfig c;
  c.time.dt_control = DtControl::fixed;
  c.scene.nx = 40;
  c.time.cfl = 10;
  c.integrator.max_iters = 1600;
  c.solver.solver = "relax";
  c.solver.alpha = 0.99;
  c.solver.relax = Relaxation::fixed;
  c.output.out = "unused";
  c.integrator.scheme = "imp-geometric";
  ImpactRun<double, 2> geo(c);
  const RunStats g = geo.advance(6);
  EXPECT_LT(g.max_state_drift, 2e-3);
  c.integrator.scheme = "imp-arithmetic";
  ImpactRun<double, 2> ari(c);
  const RunStats a = ari.advance(6);
  EXPECT_GT(a.max_state_drift, 10 * g.max_state_drift);
}

// Linear momentum is zero at t = 0 (equal and opposite patches) and the operators conserve it
// term by term: it stays at rounding level, 1e-13 of the total |momentum|.
TEST(Integrators, MomentumStaysZero) {
  for (const std::string& s : scheme_names()) {
    RunConfig c = tight(s, is_implicit(s) ? 1.0 : 0.2);
    ImpactRun<double, 2> run(c);
    EXPECT_LT(run.advance(10).max_momentum, 1e-13) << s;
  }
}

// The impact is mirror symmetric about x = 0 (u_x odd) and y = 0 (u_y odd). The discrete
// problem is symmetric too; mirrored particles differ only by summation order (rounding,
// ~1e-16 a sweep) and by the fixed-point tolerance 1e-13: 1e-10 after 20 steps leaves margin.
template <class Real, int Dim>
void expect_mirror_symmetric(const Particles<Real, Dim>& P, int nx, double tol) {
  std::vector<std::size_t> at(P.size());
  for (std::size_t i = 0; i < P.size(); ++i) at[P.ids()[i]] = i;
  const auto x = P[P.x()], u = P[P.u()];
  const Real* rho = P[P.rho()];
  for (std::size_t q = 0; q < P.size(); ++q) {
    std::array<std::size_t, Dim> ijk;
    std::size_t rest = q;
    for (int d = 0; d < Dim; ++d) {
      ijk[d] = rest % std::size_t(nx);
      rest /= std::size_t(nx);
    }
    for (int axis = 0; axis < Dim; ++axis) {
      auto m = ijk;
      m[axis] = std::size_t(nx) - 1 - m[axis];
      std::size_t qm = 0;
      for (int d = Dim - 1; d >= 0; --d) qm = qm * std::size_t(nx) + m[d];
      const std::size_t i = at[q], j = at[qm];
      for (int d = 0; d < Dim; ++d) {
        const double sign = d == axis ? -1.0 : 1.0;
        ASSERT_NEAR(double(x[d][j]), sign * double(x[d][i]), tol) << "axis " << axis << " q " << q;
        ASSERT_NEAR(double(u[d][j]), sign * double(u[d][i]), tol) << "axis " << axis << " q " << q;
      }
      ASSERT_NEAR(double(rho[j]), double(rho[i]), tol);
    }
  }
}

TEST(Integrators, ImpactStaysMirrorSymmetric) {
  ImpactRun<double, 2> run(tight("imp-geometric"));
  run.advance(20);
  expect_mirror_symmetric(run.particles, 20, 1e-10);
}

// Rebuilding the cell list before every sweep changes only summation order: the converged
// states agree to the tolerance-level differences (1e-13 per step) amplified over 10 steps.
// A skin of 1e-4 h makes the automatic mode re-sort in mid-step too (checked), so the skin
// logic, not just the per-step sort, is what is compared.
TEST(Integrators, SkinMatchesRebuildingEveryIteration) {
  RunConfig c = tight("imp-geometric", 1.5);
  c.solver.alpha = 0.3;
  c.neighbours.skin = 1e-4;
  ImpactRun<double, 2> a(c);
  c.neighbours.rebuild = Rebuild::always;
  ImpactRun<double, 2> b(c);
  a.advance(10);
  b.advance(10);
  const long sorts_auto = a.loop->stats.sorts, sorts_always = b.loop->stats.sorts;
  EXPECT_GT(sorts_auto, 10);  // more than the one sort every step starts with
  EXPECT_LT(sorts_auto, sorts_always);
  EXPECT_EQ(sorts_always, b.loop->stats.sweeps);
  for (int d = 0; d < 2; ++d) {
    const auto xa = a.by_id(a.particles.x()[d]), xb = b.by_id(b.particles.x()[d]);
    const auto ua = a.by_id(a.particles.u()[d]), ub = b.by_id(b.particles.u()[d]);
    for (std::size_t i = 0; i < xa.size(); ++i) {
      ASSERT_NEAR(xa[i], xb[i], 1e-11);
      ASSERT_NEAR(ua[i], ub[i], 1e-10);
    }
  }
  const auto ra = a.by_id(a.particles.rho()), rb = b.by_id(b.particles.rho());
  for (std::size_t i = 0; i < ra.size(); ++i) ASSERT_NEAR(ra[i], rb[i], 1e-11);
}

// Positions held at the step start (AQUAgpusph's default) also conserve the state energy:
// the proof only needs the mid-point configuration to be one configuration.
TEST(ImpGeometric, ConservesWithStartPositions) {
  RunConfig c = tight("imp-geometric");
  c.integrator.positions = MidPositions::start;
  ImpactRun<double, 2> run(c);
  EXPECT_LT(run.advance(20).max_state_drift, 1e-10);
}

// 3D: the same conservation on a small cube (8^3 particles, 1e-10 as in 2D).
TEST(ImpGeometric, ConservesIn3D) {
  RunConfig c = tight("imp-geometric");
  c.scene.dim = 3;
  c.scene.nx = 8;
  ImpactRun<double, 3> run(c);
  const RunStats st = run.advance(8);
  EXPECT_EQ(st.unconverged, 0);
  EXPECT_LT(st.max_state_drift, 1e-10);
  expect_mirror_symmetric(run.particles, 8, 1e-10);
}

// Float: the fixed point converges to float rounding (tol 1e-6); the state energy then holds
// to ~1e-6 (densities carry 7 digits, Ma^2 = 1e-2 of which are the compression): 1e-4 bound.
TEST(ImpGeometric, FloatConservesToSinglePrecision) {
  RunConfig c = tight("imp-geometric");
  c.integrator.tol = 1e-6;
  ImpactRun<float, 2> run(c);
  const RunStats st = run.advance(15);
  EXPECT_LT(st.max_state_drift, 1e-4);
}

// RK4 damps an oscillation of step phase lambda by ~lambda^6/72 per step, so over a fixed time
// its energy error falls like dt^5: halving the step must cut the drift by well over 8x (32x).
TEST(Explicit, Rk4ConvergesWithTheStep) {
  RunConfig c = tight("rk4", 0.2);
  ImpactRun<double, 2> coarse(c);
  c.time.cfl = 0.1;
  ImpactRun<double, 2> fine(c);
  const double ec = coarse.advance(15).max_state_drift, ef = fine.advance(30).max_state_drift;
  EXPECT_GT(ec, 8 * ef);
}

}  // namespace
}  // namespace impsph
