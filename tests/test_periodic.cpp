// Periodic boundaries in the driver: positions are wrapped only at a sort, with the same whole
// periods subtracted from every position field of a particle, so the run sees one continuous
// configuration. Checked against what a periodic state must do: a uniform lattice translates
// unchanged, a translated state follows the same trajectory, and neither re-sorts in mid-step.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "run_support.hpp"

namespace impsph {
namespace {

using test::RunStats;
template <class Real, int Dim>
using PeriodicRun = test::TestRun<Real, Dim>;

// A uniform lattice in the periodic unit box, density 1.01 rho0 (a pressure c0^2 / 100 pushing
// on every particle), moving at the uniform velocity U: an exact steady state of the periodic
// equations, in which every particle crosses the box's faces.
template <int Dim>
Scene translating_lattice(int nx, const std::array<double, 3>& U, bool periodic) {
  Scene sc;
  sc.dx = 1.0 / nx;
  sc.h = 2 * sc.dx;
  sc.c0 = 1;
  sc.rho0 = 1;
  if (periodic) sc.domain = periodic_box(Dim, 0.0, 1.0);
  sc.count = 1;
  for (int d = 0; d < Dim; ++d) sc.count *= std::size_t(nx);
  const double dx = sc.dx;
  sc.particle = [=](std::size_t q) {
    ParticleInit pi;
    const auto i = lattice_index(q, nx, Dim);
    for (int d = 0; d < Dim; ++d) pi.x[std::size_t(d)] = (double(i[std::size_t(d)]) + 0.5) * dx;
    pi.u = U;
    pi.rho = 1.01;
    pi.volume = std::pow(dx, Dim);
    return pi;
  };
  return sc;
}

// Every step at the given CFL: the tests count sorts and compare steps.
RunConfig config(const std::string& scheme, double cfl) {
  RunConfig c;
  c.time.dt_control = DtControl::fixed;
  c.integrator.scheme = scheme;
  c.integrator.tol = 1e-12;
  c.integrator.max_iters = 200;
  c.time.cfl = cfl;
  c.output.out = "unused";
  return c;
}

// x - y folded into [-1/2, 1/2): the distance of two positions in the periodic unit box.
double periodic_gap(double x, double y) { return x - y - std::floor(x - y + 0.5); }

// The largest deviation of the lattice from the exact translation x0 + U t and U, over `steps`.
struct Deviation {
  double position = 0, velocity = 0, density = 0;
  long sorts = 0;
};
template <class Real, int Dim>
Deviation translate(const std::string& scheme, double cfl, long steps, bool periodic) {
  const std::array<double, 3> U{0.2, 0.1, -0.15};
  PeriodicRun<Real, Dim> run(config(scheme, cfl), translating_lattice<Dim>(16, U, periodic));
  std::vector<std::array<double, 3>> x0(run.particles.size());
  for (int d = 0; d < Dim; ++d) {
    const auto x = run.by_id(run.particles.x()[d]);
    for (std::size_t i = 0; i < x.size(); ++i) x0[i][std::size_t(d)] = x[i];
  }
  const RunStats st = run.advance(steps);
  Deviation dev;
  dev.sorts = st.sorts;
  const double t = run.loop->clock.t;
  for (int d = 0; d < Dim; ++d) {
    const auto x = run.by_id(run.particles.x()[d]), u = run.by_id(run.particles.u()[d]);
    for (std::size_t i = 0; i < x.size(); ++i) {
      dev.position = std::max(dev.position, std::fabs(periodic_gap(x[i], x0[i][std::size_t(d)] + U[std::size_t(d)] * t)));
      dev.velocity = std::max(dev.velocity, std::fabs(u[i] - U[std::size_t(d)]));
    }
  }
  for (double r : run.by_id(run.particles.rho())) dev.density = std::max(dev.density, std::fabs(r - 1.01));
  return dev;
}

// 25 steps move the lattice 0.69 (IMP, CFL 1) of the box: every particle crosses a face. The
// explicit schemes' sums of ~50 terms of size p V |grad W| ~ c0^2 / (100 h) cancel to rounding
// (measured 4e-16 c0 in u), so 1e-12 bounds them with margin. An IMP step may end anywhere
// within its tolerance of the fixed point (1e-12 c0 in u, 1e-12 rho0 in rho a step; below it a
// rounding perturbation is not iterated away and grows like an explicit scheme's until the
// residual sees it): 25 tol over 25 steps (measured 5e-13). The same lattice with open faces (a
// missing image) moves its edges at ~1e-2 c0 a step. Positions wrapped inconsistently (xs
// alone, not x) would be a box length off: a sort every sweep and a jump in the translation.
// One sort a step means no re-sort in mid-step (the stages and iterates move less than
// skin/2 = h/8 from the step's first sort).
template <class Real, int Dim>
void expect_translates(const std::string& scheme, double cfl, double tol) {
  SCOPED_TRACE(scheme + " " + std::to_string(Dim) + "D " + (sizeof(Real) == 4 ? "float" : "double"));
  const long steps = 25;
  const auto dev = translate<Real, Dim>(scheme, cfl, steps, true);
  EXPECT_LT(dev.velocity, tol);
  EXPECT_LT(dev.density, tol);
  EXPECT_LT(dev.position, tol);
  EXPECT_EQ(dev.sorts, steps);
  const auto open = translate<Real, Dim>(scheme, cfl, 3, false);
  EXPECT_GT(open.velocity, 1e-3);  // the test can fail: without images the faces blow apart
}

TEST(Periodic, UniformLatticeTranslatesUnchanged) {
  const double imp = 25 * config("imp-geometric", 1).integrator.tol;
  expect_translates<double, 2>("imp-geometric", 1.0, imp);
  expect_translates<double, 2>("rk4", 0.5, 1e-12);
  expect_translates<double, 2>("symplectic", 0.5, 1e-12);
  expect_translates<double, 3>("imp-arithmetic", 1.0, imp);
  // Float: positions and velocities carry 6e-8 of the box and of c0 (measured 5e-7 after 25
  // steps), so the bound is float rounding's, 1e-5.
  expect_translates<float, 2>("imp-geometric", 1.0, 1e-5);
}

// The Taylor-Green vortex and the same vortex translated by (0.37, 0.61) in its periodic box
// (positions wrapped into it): the same discrete equations, differing only in summation order
// and in which pairs meet across a face. By id, the runs must agree to what the fixed-point
// tolerance allows: each step may end anywhere within tol = 1e-12 of its fixed point, c0 tol in
// u and rho0 tol in rho, i.e. 3e-10 and 3e-11 over 30 steps (measured 4e-13 in u, 3e-14 in x
// and rho). The translated run has particles crossing the faces and still sorts once a step.
TEST(Periodic, TranslatedStateFollowsTheSameTrajectory) {
  RunConfig c = config("imp-geometric", 2.0);
  c.solver.solver = "anderson";
  c.scene.name = "taylor-green";
  c.scene.nx = 20;
  const std::array<double, 2> shift{0.37, 0.61};
  Scene moved = make_scene(c.scene);
  moved.particle = [f = moved.particle, shift](std::size_t q) {
    ParticleInit pi = f(q);
    for (int d = 0; d < 2; ++d) {
      const double x = pi.x[std::size_t(d)] + shift[std::size_t(d)];
      pi.x[std::size_t(d)] = x - std::floor(x);
    }
    return pi;
  };
  PeriodicRun<double, 2> a(c), b(c, moved);
  std::array<std::vector<double>, 2> x0;
  for (int d = 0; d < 2; ++d) x0[std::size_t(d)] = a.by_id(a.particles.x()[d]);
  const long steps = 30;
  const RunStats sa = a.advance(steps), sb = b.advance(steps);
  EXPECT_EQ(sa.unconverged + sb.unconverged, 0);
  EXPECT_EQ(sb.sorts, steps);
  EXPECT_LT(sb.max_state_drift, 1e-10);  // the new IMP's conservation holds across the faces
  long crossed = 0;
  for (int d = 0; d < 2; ++d) {
    const auto xa = a.by_id(a.particles.x()[d]), xb = b.by_id(b.particles.x()[d]);
    const auto ua = a.by_id(a.particles.u()[d]), ub = b.by_id(b.particles.u()[d]);
    for (std::size_t i = 0; i < xa.size(); ++i) {
      ASSERT_NEAR(periodic_gap(xb[i], xa[i] + shift[std::size_t(d)]), 0.0, 1e-10) << i;
      ASSERT_NEAR(ub[i], ua[i], 1e-9) << i;
      const double s = shift[std::size_t(d)];
      crossed += std::floor(x0[std::size_t(d)][i] + s) != std::floor(xa[i] + s) ? 1 : 0;
    }
  }
  EXPECT_GT(crossed, 0);
  const auto ra = a.by_id(a.particles.rho()), rb = b.by_id(b.particles.rho());
  for (std::size_t i = 0; i < ra.size(); ++i) ASSERT_NEAR(rb[i], ra[i], 1e-10) << i;
}

// A periodic box the search does not fit in is refused when the run is put together.
TEST(Periodic, BoxShorterThanTheSearchIsRefused) {
  RunConfig c = config("imp-geometric", 1.0);
  EXPECT_THROW((PeriodicRun<double, 2>(c, translating_lattice<2>(4, {}, true))), std::invalid_argument);
}

}  // namespace
}  // namespace impsph
