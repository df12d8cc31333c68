// The Anderson fixed-point solver: same solution as relaxation, far fewer sweeps where the
// problem is close to linear, a clean report where it is not, thread-count independence.
#include <cmath>
#include <cstring>
#include <memory>

#include <gtest/gtest.h>
#include <omp.h>

#include "run_support.hpp"

namespace impsph {
namespace {

template <class Real, int Dim>
using Stepper = test::TestRun<Real, Dim>;

// Every step at the given CFL: these tests are about what the solver does within a step.
RunConfig base(double cfl, const std::string& solver) {
  RunConfig c;
  c.time.dt_control = DtControl::fixed;
  c.scene.nx = 20;
  c.time.cfl = cfl;
  c.solver.solver = solver;
  c.output.out = "unused";
  return c;
}

// Both solvers converge to |r| <= 1e-12 of the same fixed point at CFL 2 (where relaxation
// needs alpha > 0.3). The fixed point is well conditioned there (|I - J|^-1 <= ~2), so the two
// answers differ by a few times the tolerance per step: 1e-9 after 5 steps leaves margin.
TEST(Anderson, ConvergesToTheRelaxedSolution) {
  RunConfig c = base(2.0, "relax");
  c.solver.alpha = 0.5;
  c.integrator.tol = 1e-12;
  c.integrator.max_iters = 2000;
  Stepper<double, 2> relax(c);
  c.solver.solver = "anderson";
  Stepper<double, 2> anderson(c);
  const test::RunStats r = relax.advance(5), a = anderson.advance(5);
  EXPECT_EQ(r.unconverged, 0);
  EXPECT_EQ(a.unconverged, 0);
  EXPECT_LT(a.sweeps, r.sweeps);
  const auto &pa = anderson.particles, &pr = relax.particles;
  for (int d = 0; d < 2; ++d) {
    const auto ua = anderson.by_id(pa.u()[d]), ur = relax.by_id(pr.u()[d]);
    const auto xa = anderson.by_id(pa.x()[d]), xr = relax.by_id(pr.x()[d]);
    for (std::size_t i = 0; i < ua.size(); ++i) {
      ASSERT_NEAR(ua[i], ur[i], 1e-9);
      ASSERT_NEAR(xa[i], xr[i], 1e-9);
    }
  }
  const auto ra = anderson.by_id(pa.rho()), rr = relax.by_id(pr.rho());
  for (std::size_t i = 0; i < ra.size(); ++i) ASSERT_NEAR(ra[i], rr[i], 1e-9);
}

// Newton-Krylov finds the same fixed point as relaxation, as Anderson does (same argument and
// bound as above).
TEST(NewtonKrylov, ConvergesToTheRelaxedSolution) {
  RunConfig c = base(2.0, "relax");
  c.solver.alpha = 0.5;
  c.integrator.tol = 1e-12;
  c.integrator.max_iters = 2000;
  Stepper<double, 2> relax(c);
  c.solver.solver = "newton";
  c.integrator.max_iters = 100;
  Stepper<double, 2> newton(c);
  const test::RunStats r = relax.advance(5), n = newton.advance(5);
  EXPECT_EQ(r.unconverged, 0);
  EXPECT_EQ(n.unconverged, 0);
  EXPECT_LT(n.sweeps, r.sweeps);
  for (FieldId f : {relax.particles.rho(), relax.particles.x()[0], relax.particles.x()[1], relax.particles.u()[0],
                    relax.particles.u()[1]}) {
    const auto a = newton.by_id(f), b = relax.by_id(f);  // the same handles in both runs
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(a[i], b[i], 1e-9);
  }
}

// CFL 10 with the mid-point positions held at the step start (AQUAgpusph's default), where the
// map is the acoustic one: with a budget of 160 sweeps a step Anderson reaches 1e-6 every step,
// relaxation at the paper's alpha = 0.99 does not come close (0.997 gained per sweep).
TEST(Anderson, ReachesToleranceWhereRelaxationCannotAtCfl10) {
  RunConfig c = base(10.0, "anderson");
  c.scene.nx = 40;
  c.integrator.positions = MidPositions::start;
  c.solver.anderson_depth = 20;  // at this coarse resolution depth 10 needs up to ~175 sweeps
  c.integrator.tol = 1e-6;
  c.integrator.max_iters = 160;
  Stepper<double, 2> anderson(c);
  const test::RunStats a = anderson.advance(6);
  EXPECT_EQ(a.unconverged, 0);
  EXPECT_LE(a.sweeps, 6 * 160);
  c.solver.solver = "relax";
  c.solver.relax = Relaxation::fixed;
  c.solver.alpha = 0.99;
  Stepper<double, 2> relax(c);
  // 160 relaxed sweeps leave residuals ~0.5 of the initial ones: every step unconverged, and
  // the under-resolved states soon leave the mid-point rule's domain.
  try {
    relax.advance(6);
    EXPECT_EQ(relax.st.unconverged, 6);
  } catch (const Diverged&) {
    EXPECT_GE(relax.st.unconverged, 1);
  }
  // At convergence the new rule's state energy holds to the tolerance.
  EXPECT_LT(a.max_state_drift, 1e-4);
}

// Mach 0.01: particles move 0.1 h a step at CFL 10, the map is nearly affine even with
// mid-point positions, and Anderson converges there too.
TEST(Anderson, ConvergesAtCfl10LowMachWithMidPositions) {
  RunConfig c = base(10.0, "anderson");
  c.scene.nx = 40;
  c.scene.mach = 0.01;
  c.integrator.tol = 1e-8;
  c.integrator.max_iters = 400;
  Stepper<double, 2> anderson(c);
  const test::RunStats a = anderson.advance(3);
  EXPECT_EQ(a.unconverged, 0);
  EXPECT_LT(a.sweeps, 3 * 250);
}

// A deliberately hard case, CFL 20 with a small budget: no NaN ever reaches the state; the
// solver says it did not converge (or the run stops with a Diverged naming the reason).
TEST(Anderson, HardCaseReportsNonConvergenceWithoutNaN) {
  for (MidPositions pos : {MidPositions::start, MidPositions::mid}) {
    RunConfig c = base(20.0, "anderson");
    c.scene.nx = 40;
    c.integrator.positions = pos;
    c.integrator.tol = 1e-12;
    c.integrator.max_iters = 40;
    Stepper<double, 2> run(c);
    try {
      EXPECT_EQ(run.advance(3).unconverged, 3);
    } catch (const Diverged& e) {
      EXPECT_NE(std::string(e.what()).find("iteration"), std::string::npos) << e.what();
      continue;
    }
    const auto& P = run.particles;
    const auto u = P[P.u()];
    const double* rho = P[P.rho()];
    for (std::size_t i = 0; i < P.size(); ++i) {
      ASSERT_TRUE(std::isfinite(rho[i]) && rho[i] > 0);
      ASSERT_TRUE(std::isfinite(u[0][i]) && std::isfinite(u[1][i]));
    }
  }
}

// The least-squares dot products are summed in fixed chunks: 1 and 2 threads give the same bits.
TEST(Anderson, ThreadCountDoesNotChangeBits) {
  RunConfig c = base(3.0, "anderson");
  c.integrator.tol = 1e-10;
  c.integrator.max_iters = 100;
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  Stepper<double, 2> one(c);
  const long sweeps_one = one.advance(3).sweeps;
  omp_set_num_threads(2);
  Stepper<double, 2> two(c);
  const long sweeps_two = two.advance(3).sweeps;
  omp_set_num_threads(saved);
  EXPECT_EQ(sweeps_one, sweeps_two);
  const auto &p1 = one.particles, &p2 = two.particles;
  const std::size_t bytes = p1.size() * sizeof(double);
  for (int d = 0; d < 2; ++d) EXPECT_EQ(0, std::memcmp(p1[p1.u()[d]], p2[p2.u()[d]], bytes));
  EXPECT_EQ(0, std::memcmp(p1[p1.rho()], p2[p2.rho()], bytes));
}

// 3D and float run through the same solver.
TEST(Anderson, Works3DAndFloat) {
  RunConfig c = base(2.0, "anderson");
  c.scene.dim = 3;
  c.scene.nx = 8;
  c.integrator.tol = 1e-11;
  c.integrator.max_iters = 200;
  Stepper<double, 3> d3(c);
  const test::RunStats s3 = d3.advance(4);
  EXPECT_EQ(s3.unconverged, 0);
  EXPECT_LT(s3.max_state_drift, 1e-9);  // converged to 1e-11: energy to that level over 4 steps
  RunConfig f = base(2.0, "anderson");
  f.integrator.tol = 1e-5;
  f.integrator.max_iters = 200;
  Stepper<float, 2> fl(f);
  const test::RunStats sf = fl.advance(4);
  EXPECT_EQ(sf.unconverged, 0);
  EXPECT_LT(sf.max_state_drift, 1e-4);  // float densities: 7 digits, see the float IMP test
}

}  // namespace
}  // namespace impsph
