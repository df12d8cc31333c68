// The periodic scenes against their exact solutions: the acoustic wave's frequency and amplitude
// under each scheme against the scheme's own amplification factor, and the Taylor-Green
// vortex's velocity error against resolution.
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "io/writers.hpp"
#include "run_support.hpp"

namespace impsph {
namespace {

template <class Real, int Dim>
using SceneRun = test::TestRun<Real, Dim>;

// The standing wave's two modal amplitudes after every step: the density's on cos(k x) and the
// velocity's on sin(k x) (least-squares projections at the particles' positions), in units of
// the amplitude A rho0 and A c0.
struct WaveRecord : RunObserver<double, 2> {
  explicit WaveRecord(double amplitude, double c0) : A(amplitude), c0(c0) {}
  void on_step(const RunLoop<double, 2>& loop, const StepReport&, double) override { record(loop.particles()); }
  void record(const Particles<double, 2>& P) {
    const double k = 2 * 3.14159265358979323846;
    const auto s = deterministic_sums<4>(P.size(), [&](std::size_t i) {
      const double x = P[P.x()[0]][i], c = std::cos(k * x), sn = std::sin(k * x);
      return std::array<double, 4>{(P[P.rho()][i] - 1) * c, c * c, P[P.u()[0]][i] * sn, sn * sn};
    });
    density.push_back(s[0] / s[1] / A);
    velocity.push_back(s[2] / s[3] / (A * c0));
  }
  double A, c0;
  std::vector<double> density, velocity;
};

// A linear two-dimensional motion sampled at equal steps, q_n = Re(z lambda^n) for both
// sequences, obeys q_n+1 = 2 Re(lambda) q_n - |lambda|^2 q_n-1 exactly (Prony): the least-squares
// fit of those two coefficients over both sequences gives the step's rotation arg(lambda) and
// amplification |lambda|, with no assumption on the phase or the shape of the orbit.
std::complex<double> fitted_step(const WaveRecord& w) {
  std::vector<std::array<double, 3>> rows;
  for (const auto* q : {&w.density, &w.velocity})
    for (std::size_t n = 1; n + 1 < q->size(); ++n) rows.push_back({(*q)[n], (*q)[n - 1], (*q)[n + 1]});
  Eigen::MatrixXd M(rows.size(), 2);
  Eigen::VectorXd b(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    M(long(r), 0) = rows[r][0];
    M(long(r), 1) = rows[r][1];
    b(long(r)) = rows[r][2];
  }
  const Eigen::Vector2d c = M.colPivHouseholderQr().solve(b);
  const double modulus = std::sqrt(-c(1));
  return std::polar(modulus, std::acos(c(0) / (2 * modulus)));
}

struct WaveRun {
  double dt;
  std::complex<double> step;  // the fitted lambda
  double energy_growth;       // E_N / E_0
};

// The 2D wave at nx 32 (mode 1, A = 1e-3, Ma 0.1: c0 = 10), `steps` steps of one scheme.
WaveRun wave(const std::string& scheme, double cfl, long steps) {
  RunConfig c;
  c.time.dt_control = DtControl::fixed;  // the theory is per step of the given CFL
  c.scene.name = "acoustic-wave";
  c.scene.nx = 32;
  c.time.cfl = cfl;
  c.integrator.scheme = scheme;
  c.integrator.tol = 1e-12;
  c.integrator.max_iters = 400;
  if (is_implicit(scheme)) c.solver.solver = "anderson";
  c.output.out = "unused";
  SceneRun<double, 2> run(c);
  WaveRecord w(c.scene.amplitude, run.scene.c0);
  w.record(run.particles);
  run.loop->observe(&w);
  for (long n = 0; n < steps; ++n) {
    try {
      run.loop->step(run.dt);
    } catch (const Diverged&) {
      return {run.dt, std::complex<double>(std::nan(""), 0), std::numeric_limits<double>::infinity()};
    }
  }
  EXPECT_EQ(run.st.unconverged, 0) << scheme;
  return {run.dt, fitted_step(w), run.loop->ledger.now.total() / run.loop->ledger.E0};
}

// The amplification factors of the schemes for du/dt = i w u, at x = w dt.
std::complex<double> imp_factor(double x) { return std::complex<double>(1, x / 2) / std::complex<double>(1, -x / 2); }
std::complex<double> rk4_factor(double x) {
  const std::complex<double> z(0, x);
  return 1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0;
}
// DualSPHysics's Symplectic on u and rho is the explicit mid-point rule (its positions barely
// move in a wave of amplitude 1e-3; the density update's Pade form differs at O(A^2)).
std::complex<double> midpoint_factor(double x) {
  const std::complex<double> z(0, x);
  return 1.0 + z + z * z / 2.0;
}

// On a periodic lattice the wave cos(k x) is an eigenmode of the linearised SPH operators: it
// oscillates at one SPH frequency w_h (below c0 k: the kernel smooths the gradient), and each
// scheme maps it to its own step lambda(w_h dt): the IMP to e^(i theta), tan(theta / 2) = w_h dt / 2,
// |lambda| = 1 at every CFL. w_h is measured with RK4 at CFL 0.1 (phase error (w dt)^4 / 30 =
// 7e-8 relative). Each measured step then matches the scheme's factor to 1e-5 in phase and
// modulus: the rest is the wave's nonlinearity and the projection on moving particles, O(A^2)
// = 1e-6 (measured 1e-7 to 2.5e-7), the fixed-point tolerance 1e-12, and the fit (exact for a
// linear motion). The IMP's rotation is 1.2 % below the naive w_h dt at CFL 1, 43 % at CFL 10.
TEST(AcousticWave, FrequencyAndAmplitudeFollowEachSchemesFactor) {
  const WaveRun ref = wave("rk4", 0.1, 100);
  const double w_h = std::arg(ref.step) / ref.dt, c0 = 10, k = 2 * 3.14159265358979323846;
  EXPECT_LT(w_h, 0.99 * c0 * k);  // measured 0.978 c0 k at k h = 0.39
  EXPECT_GT(w_h, 0.95 * c0 * k);
  struct Case {
    const char* scheme;
    double cfl;
    long steps;
    std::complex<double> (*factor)(double);
  };
  std::vector<std::complex<double>> measured;
  for (const Case& cs : {Case{"imp-geometric", 1, 16, imp_factor}, Case{"imp-geometric", 5, 8, imp_factor},
                         Case{"imp-geometric", 10, 8, imp_factor}, Case{"imp-arithmetic", 10, 8, imp_factor},
                         Case{"rk4", 1, 16, rk4_factor}, Case{"rk4", 2, 8, rk4_factor},
                         Case{"symplectic", 1, 16, midpoint_factor}}) {
    SCOPED_TRACE(std::string(cs.scheme) + " at CFL " + std::to_string(cs.cfl));
    const WaveRun r = wave(cs.scheme, cs.cfl, cs.steps);
    const double x = w_h * r.dt;
    const std::complex<double> theory = cs.factor(x);
    EXPECT_NEAR(std::arg(r.step) / std::arg(theory), 1.0, 1e-5);
    EXPECT_NEAR(std::abs(r.step), std::abs(theory), 1e-5);
    if (cs.factor == imp_factor) {
      EXPECT_GT(std::fabs(std::arg(r.step) - x), 1e-2 * x);  // not the naive rotation w_h dt
    }
    measured.push_back(r.step);
  }
  // What the factors mean, measured: the IMP keeps the amplitude at CFL 10 (to 1e-5 a step),
  // RK4 damps it by (w dt)^6 / 144 a step (1.3e-3 at CFL 2), the Symplectic grows it by
  // (w dt)^4 / 8 a step (2.7e-3 at CFL 1), which becomes a blow-up above w dt = 2 (CFL 5.2):
  // at CFL 6 the energy grows more than 100-fold in 4 steps (|lambda|^8 = 4e3 for the wave alone).
  EXPECT_NEAR(std::abs(measured[2]), 1.0, 1e-5);
  EXPECT_GT(1 - std::abs(measured[5]), 1e-3);
  EXPECT_GT(std::abs(measured[6]) - 1, 2e-3);
  EXPECT_GT(wave("symplectic", 6, 4).energy_growth, 100);
}

// The inviscid Taylor-Green vortex (Ma 0.02, h/dx 3) against the steady incompressible solution:
// the largest velocity error over t c0 <= 0.25, RK4 at CFL 0.25 (halving the step changes it by
// less than 1e-3 relative). The error is the kernel's smoothing of the pressure gradient,
// second order in h (observed 2.5 and 2.1 from nx 16 to 32 to 64); each doubling must cut it by
// more than 2^1.5. At fixed h/dx the lattice sum's own error (resolution-independent) caps the
// convergence: at h/dx 2 it is reached near nx 64 (1e-2 Ma), at h/dx 3 it is below 1e-4 Ma.
TEST(TaylorGreen, VelocityErrorFallsWithResolution) {
  std::vector<double> errors;
  for (int nx : {16, 32, 64}) {
    RunConfig c;
    c.time.dt_control = DtControl::fixed;
    c.scene.name = "taylor-green";
    c.scene.nx = nx;
    c.scene.hdx = 3;
    c.scene.mach = 0.02;
    c.time.cfl = 0.25;
    c.time.t_end = 0.25;
    c.integrator.scheme = "rk4";
    c.output.out = "unused";
    SceneRun<double, 2> run(c);
    double worst = 0;
    for (long n = 0; n < run.total_steps(); ++n) {
      run.loop->step(run.next_dt());
      worst = std::max(worst, solution_errors(run.particles, *run.model, run.scene.exact, run.loop->clock.t)[0]);
    }
    errors.push_back(worst);
  }
  for (std::size_t i = 1; i < errors.size(); ++i)
    EXPECT_GT(errors[i - 1] / errors[i], std::pow(2.0, 1.5)) << "nx " << (8 << i) << " to " << (16 << i);
  EXPECT_LT(errors.back(), 1e-3);  // measured 3.5e-4 at nx 64
}

}  // namespace
}  // namespace impsph
