// The Anderson fixed-point solver: same solution as relaxation, far fewer sweeps where the
// problem is close to linear, a clean report where it is not, thread-count independence.
#include <cmath>
#include <cstring>
#include <memory>

#include <gtest/gtest.h>
#include <omp.h>

#include "integrator.hpp"
#include "scene.hpp"

namespace impsph {
namespace {

template <class Real, int Dim>
struct Stepper {
  Scene<Real, Dim> scene;
  std::unique_ptr<Integrator<Real, Dim>> integrator;
  double E0;
  long sweeps = 0, unconverged = 0;
  double max_drift = 0;

  explicit Stepper(const RunConfig& c) : scene(normal_impact<Real, Dim>(c)) {
    auto& s = scene.state;
    E0 = state_energies<Real, Dim>(s.u, s.rho, s.m, scene.eos).total();
    integrator = make_integrator<Real, Dim>(s, scene.eos, integrator_settings(c, scene.h, E0));
  }
  void advance(int steps) {
    for (int k = 0; k < steps; ++k) {
      const StepReport r = integrator->step(scene.state, scene.dt);
      sweeps += r.sweeps;
      unconverged += r.converged ? 0 : 1;
      const auto& s = scene.state;
      max_drift = std::max(max_drift, std::fabs(state_energies<Real, Dim>(s.u, s.rho, s.m, scene.eos).total() - E0) / E0);
    }
  }
  // Fields by original particle id.
  std::vector<double> by_id(const AlignedVector<Real>& f) const {
    std::vector<double> out(f.size());
    for (std::size_t i = 0; i < f.size(); ++i) out[scene.state.id[i]] = double(f[i]);
    return out;
  }
};

RunConfig base(double cfl, Solver solver) {
  RunConfig c;
  c.nx = 20;
  c.cfl = cfl;
  c.solver = solver;
  c.out = "unused";
  return c;
}

// Both solvers converge to |r| <= 1e-12 of the same fixed point at CFL 2 (where relaxation
// needs alpha > 0.3). The fixed point is well conditioned there (|I - J|^-1 <= ~2), so the two
// answers differ by a few times the tolerance per step: 1e-9 after 5 steps leaves margin.
TEST(Anderson, ConvergesToTheRelaxedSolution) {
  RunConfig c = base(2.0, Solver::relax);
  c.alpha = 0.5;
  c.tol = 1e-12;
  c.max_iters = 2000;
  Stepper<double, 2> relax(c);
  c.solver = Solver::anderson;
  Stepper<double, 2> anderson(c);
  relax.advance(5);
  anderson.advance(5);
  EXPECT_EQ(relax.unconverged, 0);
  EXPECT_EQ(anderson.unconverged, 0);
  EXPECT_LT(anderson.sweeps, relax.sweeps);
  const auto &a = anderson.scene.state, &r = relax.scene.state;
  for (int d = 0; d < 2; ++d) {
    const auto ua = anderson.by_id(a.u[d]), ur = relax.by_id(r.u[d]);
    const auto xa = anderson.by_id(a.x[d]), xr = relax.by_id(r.x[d]);
    for (std::size_t i = 0; i < ua.size(); ++i) {
      ASSERT_NEAR(ua[i], ur[i], 1e-9);
      ASSERT_NEAR(xa[i], xr[i], 1e-9);
    }
  }
  const auto ra = anderson.by_id(a.rho), rr = relax.by_id(r.rho);
  for (std::size_t i = 0; i < ra.size(); ++i) ASSERT_NEAR(ra[i], rr[i], 1e-9);
}

// CFL 10 with the mid-point positions held at the step start (AQUAgpusph's default), where the
// map is the acoustic one: with a budget of 160 sweeps a step Anderson reaches 1e-6 every step,
// relaxation at the paper's alpha = 0.99 does not come close (0.997 gained per sweep).
TEST(Anderson, ReachesToleranceWhereRelaxationCannotAtCfl10) {
  RunConfig c = base(10.0, Solver::anderson);
  c.nx = 40;
  c.positions = MidPositions::start;
  c.anderson_depth = 20;  // at this coarse resolution depth 10 needs up to ~175 sweeps
  c.tol = 1e-6;
  c.max_iters = 160;
  Stepper<double, 2> anderson(c);
  anderson.advance(6);
  EXPECT_EQ(anderson.unconverged, 0);
  EXPECT_LE(anderson.sweeps, 6 * 160);
  c.solver = Solver::relax;
  c.relax = Relaxation::fixed;
  c.alpha = 0.99;
  Stepper<double, 2> relax(c);
  // 160 relaxed sweeps leave residuals ~0.5 of the initial ones: every step unconverged, and
  // the under-resolved states soon leave the mid-point rule's domain.
  try {
    relax.advance(6);
    EXPECT_EQ(relax.unconverged, 6);
  } catch (const Diverged&) {
    EXPECT_GE(relax.unconverged, 1);
  }
  // At convergence the new rule's state energy holds to the tolerance.
  EXPECT_LT(anderson.max_drift, 1e-4);
}

// Mach 0.01: particles move 0.1 h a step at CFL 10, the map is nearly affine even with
// mid-point positions, and Anderson converges there too.
TEST(Anderson, ConvergesAtCfl10LowMachWithMidPositions) {
  RunConfig c = base(10.0, Solver::anderson);
  c.nx = 40;
  c.mach = 0.01;
  c.tol = 1e-8;
  c.max_iters = 400;
  Stepper<double, 2> anderson(c);
  anderson.advance(3);
  EXPECT_EQ(anderson.unconverged, 0);
  EXPECT_LT(anderson.sweeps, 3 * 250);
}

// A deliberately hard case, CFL 20 with a small budget: no NaN ever reaches the state; the
// solver says it did not converge (or the run stops with a Diverged naming the reason).
TEST(Anderson, HardCaseReportsNonConvergenceWithoutNaN) {
  for (MidPositions pos : {MidPositions::start, MidPositions::mid}) {
    RunConfig c = base(20.0, Solver::anderson);
    c.nx = 40;
    c.positions = pos;
    c.tol = 1e-12;
    c.max_iters = 40;
    Stepper<double, 2> run(c);
    try {
      run.advance(3);
      EXPECT_EQ(run.unconverged, 3);
    } catch (const Diverged& e) {
      EXPECT_NE(std::string(e.what()).find("iteration"), std::string::npos) << e.what();
      continue;
    }
    const auto& s = run.scene.state;
    for (std::size_t i = 0; i < s.n; ++i) {
      ASSERT_TRUE(std::isfinite(s.rho[i]) && s.rho[i] > 0);
      ASSERT_TRUE(std::isfinite(s.u[0][i]) && std::isfinite(s.u[1][i]));
    }
  }
}

// The least-squares dot products are summed in fixed chunks: 1 and 2 threads give the same bits.
TEST(Anderson, ThreadCountDoesNotChangeBits) {
  RunConfig c = base(3.0, Solver::anderson);
  c.tol = 1e-10;
  c.max_iters = 100;
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  Stepper<double, 2> one(c);
  one.advance(3);
  omp_set_num_threads(2);
  Stepper<double, 2> two(c);
  two.advance(3);
  omp_set_num_threads(saved);
  EXPECT_EQ(one.sweeps, two.sweeps);
  for (int d = 0; d < 2; ++d)
    EXPECT_EQ(0, std::memcmp(one.scene.state.u[d].data(), two.scene.state.u[d].data(), one.scene.state.n * sizeof(double)));
  EXPECT_EQ(0, std::memcmp(one.scene.state.rho.data(), two.scene.state.rho.data(), one.scene.state.n * sizeof(double)));
}

// 3D and float run through the same solver.
TEST(Anderson, Works3DAndFloat) {
  RunConfig c = base(2.0, Solver::anderson);
  c.dim = 3;
  c.nx = 8;
  c.tol = 1e-11;
  c.max_iters = 200;
  Stepper<double, 3> d3(c);
  d3.advance(4);
  EXPECT_EQ(d3.unconverged, 0);
  EXPECT_LT(d3.max_drift, 1e-9);  // converged to 1e-11: energy to that level over 4 steps
  RunConfig f = base(2.0, Solver::anderson);
  f.tol = 1e-5;
  f.max_iters = 200;
  Stepper<float, 2> fl(f);
  fl.advance(4);
  EXPECT_EQ(fl.unconverged, 0);
  EXPECT_LT(fl.max_drift, 1e-4);  // float densities: 7 digits, see the float IMP test
}

}  // namespace
}  // namespace impsph
