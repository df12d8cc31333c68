// The integrators on the normal impact: energy conservation of the new IMP, drift of the old,
// CFL 10, momentum, mirror symmetry, the neighbour structure, 3D and float.
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "integrator.hpp"
#include "scene.hpp"

namespace impsph {
namespace {

struct RunStats {
  double max_state_drift = 0;     // max_n |E_n - E_0| / E_0
  double max_state_vs_int = 0;    // max_n |E_n - E_int,n| / E_0
  double max_momentum = 0;        // max_n |sum m u| / sum m |u_0|
  long unconverged = 0;
  long steps = 0;
};

template <class Real, int Dim>
struct ImpactRun {
  Scene<Real, Dim> scene;
  std::unique_ptr<Integrator<Real, Dim>> integrator;
  double E0 = 0;

  explicit ImpactRun(const RunConfig& c) : scene(normal_impact<Real, Dim>(c)) {
    auto& s = scene.state;
    const auto e = state_energies<Real, Dim>(s.u, s.rho, s.m, scene.eos);
    E0 = e.total();
    s.ek_int = e.kinetic;
    s.ec_int = e.compression;
    integrator = make_integrator<Real, Dim>(s, scene.eos, integrator_settings(c, scene.h, E0));
  }

  RunStats advance(long steps) {
    RunStats st;
    auto& s = scene.state;
    double mom_scale = 0;
    for (std::size_t i = 0; i < s.n; ++i) mom_scale += double(s.m[i]) * std::fabs(double(s.u[Dim - 1][i]));
    for (long k = 0; k < steps; ++k) {
      const StepReport r = integrator->step(s, scene.dt);
      s.t += scene.dt;
      ++s.step;
      s.ek_int += scene.dt * r.powers.kinetic;
      s.ec_int += scene.dt * r.powers.compression;
      const double E = state_energies<Real, Dim>(s.u, s.rho, s.m, scene.eos).total();
      st.max_state_drift = std::max(st.max_state_drift, std::fabs(E - E0) / E0);
      st.max_state_vs_int = std::max(st.max_state_vs_int, std::fabs(E - s.ek_int - s.ec_int) / E0);
      for (int d = 0; d < Dim; ++d) {
        double p = 0;
        for (std::size_t i = 0; i < s.n; ++i) p += double(s.m[i]) * double(s.u[d][i]);
        st.max_momentum = std::max(st.max_momentum, std::fabs(p) / mom_scale);
      }
      st.unconverged += r.converged ? 0 : 1;
      ++st.steps;
    }
    return st;
  }
};

RunConfig tight(Scheme scheme, double cfl = 1.0) {
  RunConfig c;
  c.nx = 20;
  c.cfl = cfl;
  c.scheme = scheme;
  c.tol = 1e-13;
  c.max_iters = 400;
  c.out = "unused";
  return c;
}

// New IMP, CFL 1, converged to 1e-13: the state energy is conserved to the fixed-point residual
// and rounding (~1e-13 per step over 30 steps), so 1e-10 over the run has ample margin, while
// being four orders of magnitude below what the old rule gives (next test).
TEST(ImpGeometric, ConservesStateEnergyAtCfl1) {
  ImpactRun<double, 2> run(tight(Scheme::imp_geometric));
  const RunStats st = run.advance(30);
  EXPECT_EQ(st.unconverged, 0);
  EXPECT_LT(st.max_state_drift, 1e-10);
  EXPECT_LT(st.max_state_vs_int, 1e-10);  // E tracks E_int
}

// Old IMP under the same settings: the integrated energy is still conserved (skew-adjointness)
// but the state energy departs from it by the mid-point rule's inconsistency, O(dt^2) per step.
TEST(ImpArithmetic, StateEnergyDepartsFromIntegrated) {
  ImpactRun<double, 2> geo(tight(Scheme::imp_geometric));
  ImpactRun<double, 2> ari(tight(Scheme::imp_arithmetic));
  const RunStats g = geo.advance(30), a = ari.advance(30);
  EXPECT_EQ(a.unconverged, 0);
  EXPECT_GT(a.max_state_vs_int, 1e-4);  // measured 7.6e-3
  EXPECT_GT(a.max_state_vs_int, 1e5 * g.max_state_vs_int);
  // Its integrated energy is still flat: E_int - E_0 is pure rounding.
  const auto& s = ari.scene.state;
  EXPECT_LT(std::fabs(s.ek_int + s.ec_int - ari.E0) / ari.E0, 1e-12);
}

// The paper's setting: CFL 10, 1600 relaxed iterations from alpha = 0.99. Relaxation only gets
// residuals to ~1e-3 there, yet the new rule keeps the state energy within ~3e-4 (METHOD.md);
// 2e-3 bounds it with margin while the old rule's drift is ~100x larger.
TEST(ImpGeometric, BoundedDriftAtCfl10) {
  RunConfig c;
  c.nx = 40;
  c.cfl = 10;
  c.max_iters = 1600;
  c.alpha = 0.99;
  c.relax = Relaxation::fixed;
  c.out = "unused";
  c.scheme = Scheme::imp_geometric;
  ImpactRun<double, 2> geo(c);
  const RunStats g = geo.advance(6);
  EXPECT_LT(g.max_state_drift, 2e-3);
  c.scheme = Scheme::imp_arithmetic;
  ImpactRun<double, 2> ari(c);
  const RunStats a = ari.advance(6);
  EXPECT_GT(a.max_state_drift, 10 * g.max_state_drift);
}

// Linear momentum is zero at t = 0 (equal and opposite patches) and the operators conserve it
// term by term: it stays at rounding level, 1e-13 of the total |momentum|.
TEST(Integrators, MomentumStaysZero) {
  for (Scheme s : {Scheme::imp_geometric, Scheme::imp_arithmetic, Scheme::symplectic, Scheme::heun, Scheme::rk4}) {
    RunConfig c = tight(s, is_imp(s) ? 1.0 : 0.2);
    ImpactRun<double, 2> run(c);
    EXPECT_LT(run.advance(10).max_momentum, 1e-13) << to_string(s);
  }
}

// The impact is mirror symmetric about x = 0 (u_x odd) and y = 0 (u_y odd). The discrete
// problem is symmetric too; mirrored particles differ only by summation order (rounding,
// ~1e-16 a sweep) and by the fixed-point tolerance 1e-13: 1e-10 after 20 steps leaves margin.
template <class Real, int Dim>
void expect_mirror_symmetric(const State<Real, Dim>& s, int nx, double tol) {
  std::vector<std::size_t> at(s.n);
  for (std::size_t i = 0; i < s.n; ++i) at[s.id[i]] = i;
  for (std::size_t q = 0; q < s.n; ++q) {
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
        ASSERT_NEAR(double(s.x[d][j]), sign * double(s.x[d][i]), tol) << "axis " << axis << " q " << q;
        ASSERT_NEAR(double(s.u[d][j]), sign * double(s.u[d][i]), tol) << "axis " << axis << " q " << q;
      }
      ASSERT_NEAR(double(s.rho[j]), double(s.rho[i]), tol);
    }
  }
}

TEST(Integrators, ImpactStaysMirrorSymmetric) {
  ImpactRun<double, 2> run(tight(Scheme::imp_geometric));
  run.advance(20);
  expect_mirror_symmetric(run.scene.state, 20, 1e-10);
}

// Rebuilding the cell list before every sweep changes only summation order: the converged
// states agree to the tolerance-level differences (1e-13 per step) amplified over 10 steps.
// A skin of 1e-4 h makes the automatic mode re-sort in mid-step too (checked), so the skin
// logic, not just the per-step sort, is what is compared.
TEST(Integrators, SkinMatchesRebuildingEveryIteration) {
  RunConfig c = tight(Scheme::imp_geometric, 1.5);
  c.alpha = 0.3;
  c.skin = 1e-4;
  ImpactRun<double, 2> a(c);
  c.rebuild = Rebuild::always;
  ImpactRun<double, 2> b(c);
  long sorts_auto = 0, sorts_always = 0, sweeps = 0;
  for (int k = 0; k < 10; ++k) {
    const StepReport ra = a.integrator->step(a.scene.state, a.scene.dt);
    const StepReport rb = b.integrator->step(b.scene.state, b.scene.dt);
    sorts_auto += ra.sorts;
    sorts_always += rb.sorts;
    sweeps += rb.sweeps;
  }
  EXPECT_GT(sorts_auto, 10);          // more than the one sort every step starts with
  EXPECT_LT(sorts_auto, sorts_always);
  EXPECT_EQ(sorts_always, sweeps);
  const auto &sa = a.scene.state, &sb = b.scene.state;
  std::vector<std::size_t> at(sb.n);
  for (std::size_t i = 0; i < sb.n; ++i) at[sb.id[i]] = i;
  for (std::size_t i = 0; i < sa.n; ++i) {
    const std::size_t j = at[sa.id[i]];
    for (int d = 0; d < 2; ++d) {
      ASSERT_NEAR(sa.x[d][i], sb.x[d][j], 1e-11);
      ASSERT_NEAR(sa.u[d][i], sb.u[d][j], 1e-10);
    }
    ASSERT_NEAR(sa.rho[i], sb.rho[j], 1e-11);
  }
}

// Positions held at the step start (AQUAgpusph's default) also conserve the state energy:
// the proof only needs the mid-point configuration to be one configuration.
TEST(ImpGeometric, ConservesWithStartPositions) {
  RunConfig c = tight(Scheme::imp_geometric);
  c.positions = MidPositions::start;
  ImpactRun<double, 2> run(c);
  EXPECT_LT(run.advance(20).max_state_drift, 1e-10);
}

// 3D: the same conservation on a small cube (8^3 particles, 1e-10 as in 2D).
TEST(ImpGeometric, ConservesIn3D) {
  RunConfig c = tight(Scheme::imp_geometric);
  c.dim = 3;
  c.nx = 8;
  ImpactRun<double, 3> run(c);
  const RunStats st = run.advance(8);
  EXPECT_EQ(st.unconverged, 0);
  EXPECT_LT(st.max_state_drift, 1e-10);
  expect_mirror_symmetric(run.scene.state, 8, 1e-10);
}

// Float: the fixed point converges to float rounding (tol 1e-6); the state energy then holds
// to ~1e-6 (densities carry 7 digits, Ma^2 = 1e-2 of which are the compression): 1e-4 bound.
TEST(ImpGeometric, FloatConservesToSinglePrecision) {
  RunConfig c = tight(Scheme::imp_geometric);
  c.tol = 1e-6;
  ImpactRun<float, 2> run(c);
  const RunStats st = run.advance(15);
  EXPECT_LT(st.max_state_drift, 1e-4);
}

// RK4 damps an oscillation of step phase lambda by ~lambda^6/72 per step, so over a fixed time
// its energy error falls like dt^5: halving the step must cut the drift by well over 8x (32x).
TEST(Explicit, Rk4ConvergesWithTheStep) {
  RunConfig c = tight(Scheme::rk4, 0.2);
  ImpactRun<double, 2> coarse(c);
  c.cfl = 0.1;
  ImpactRun<double, 2> fine(c);
  const double ec = coarse.advance(15).max_state_drift, ef = fine.advance(30).max_state_drift;
  EXPECT_GT(ec, 8 * ef);
}

}  // namespace
}  // namespace impsph
