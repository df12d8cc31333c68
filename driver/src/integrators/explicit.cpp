// Explicit baselines users compare with: the DualSPHysics "Symplectic" (position-Verlet
// predictor-corrector), improved Euler (Heun) and classical RK4. All conditionally stable.
#include <array>
#include <string>

#include "integrators/integrator.hpp"

namespace impsph {

namespace {

template <class M>
class ExplicitIntegrator : public Integrator<typename M::real_type, M::dim> {
 public:
  using Real = typename M::real_type;
  static constexpr int Dim = M::dim;
  using Vec = VectorId<Dim>;

  ExplicitIntegrator(const M& model, const IntegratorSpec& spec, Particles<Real, Dim>& P)
      : model_(model), nb_(model.kernel.support, spec.model.h, spec.neighbours) {
    xs_ = P.add_vector("stage.x", Keep::scratch, /*position=*/true);
    us_ = P.add_vector("stage.u", Keep::scratch);
    rhos_ = P.add("stage.rho", Keep::scratch);
    a_ = P.add_vector("stage.a", Keep::scratch);
    d_ = P.add("stage.d", Keep::scratch);
    acc_x_ = P.add_vector("sum.x", Keep::scratch);
    acc_u_ = P.add_vector("sum.u", Keep::scratch);
    acc_rho_ = P.add("sum.rho", Keep::scratch);
    vol_ = P.add("stage.vol", Keep::scratch);
    p_ = P.add("stage.p", Keep::scratch);
    grad_ = P.add_vector("stage.grad_p", Keep::scratch);
    div_ = P.add("stage.div_u", Keep::scratch);
  }

  long sweeps() const override { return nb_.sweeps(); }
  long sorts() const override { return nb_.sorts(); }
  long list_widenings() const override { return nb_.list_widenings(); }
  SolverWork work() const override {
    SolverWork w;
    w.sweeps_s = nb_.sweep_seconds();
    return w;
  }

 protected:
  // Rates a_, d_ at (x, u, rho) with V = m/rho and p = p(rho).
  Powers rates(Particles<Real, Dim>& P, const Vec& x, const Vec& u, FieldId rho_id) {
    {
      const std::size_t n = P.size();
      const Real* rho = P[rho_id];
      const Real* m = P[P.m()];
      Real *vol = P[vol_], *p = P[p_];
#pragma omp parallel for schedule(static)
      for (std::size_t i = 0; i < n; ++i) {
        vol[i] = m[i] / rho[i];
        p[i] = model_.eos.pressure(rho[i]);
      }
    }
    // May reorder every field (and, distributed, migrate: the owned count changes): the arrays
    // and the count are looked up after it.
    nb_.prepare(P, x);
    const std::size_t n = P.size();
    const auto& C = P;
    nb_.sweep(model_.kernel, P, x, u, vol_, p_, grad_, div_);
    const auto grad = P[grad_], a = P[a_];
    const auto uc = C[u];
    const Real *div = P[div_], *rho = P[rho_id], *vol = P[vol_], *p = P[p_];
    Real* d = P[d_];
    const auto s = global_sums<2>(P.comm(), n, [&](std::size_t i) {
      M::rates(grad, div, rho, i, a, d);
      return M::powers(grad, div, uc, vol, p, i);
    });
    return {s[0], s[1]};
  }

  // Stage state y_s = y_n + c (x-rate, a_, d_), where the x-rate is the velocity u_rate.
  void make_stage(Particles<Real, Dim>& P, const Vec& u_rate_id, Real c) {
    const std::size_t n = P.size();
    const auto& C = P;
    const auto x = C[P.x()], u = C[P.u()], u_rate = C[u_rate_id], a = C[a_];
    const Real *rho = C[P.rho()], *d = C[d_];
    const auto xs = P[xs_], us = P[us_];
    Real* rhos = P[rhos_];
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        xs[k][i] = x[k][i] + c * u_rate[k][i];
        us[k][i] = u[k][i] + c * a[k][i];
      }
      rhos[i] = rho[i] + c * d[i];
    }
    check_physical<Real, Dim>(C[xs_], C[us_], rhos, n, "intermediate stage", P.comm());
  }

  // acc += w * (x-rate, a_, d_); first starts the sums.
  void accumulate(Particles<Real, Dim>& P, const Vec& u_rate_id, Real w, bool first) {
    const std::size_t n = P.size();
    const auto& C = P;
    const auto u_rate = C[u_rate_id], a = C[a_];
    const Real* d = C[d_];
    const auto acc_x = P[acc_x_], acc_u = P[acc_u_];
    Real* acc_rho = P[acc_rho_];
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        acc_x[k][i] = (first ? Real(0) : acc_x[k][i]) + w * u_rate[k][i];
        acc_u[k][i] = (first ? Real(0) : acc_u[k][i]) + w * a[k][i];
      }
      acc_rho[i] = (first ? Real(0) : acc_rho[i]) + w * d[i];
    }
  }

  void apply_accumulated(Particles<Real, Dim>& P, Real c) {
    const std::size_t n = P.size();
    const auto& C = P;
    const auto acc_x = C[acc_x_], acc_u = C[acc_u_];
    const Real* acc_rho = C[acc_rho_];
    const auto x = P[P.x()], u = P[P.u()];
    Real* rho = P[P.rho()];
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        x[k][i] += c * acc_x[k][i];
        u[k][i] += c * acc_u[k][i];
      }
      rho[i] += c * acc_rho[i];
    }
  }

  StepReport report(long sweeps0, long sorts0, Powers p) const {
    StepReport r;
    r.sweeps = nb_.sweeps() - sweeps0;
    r.sorts = nb_.sorts() - sorts0;
    r.powers = p;
    return r;
  }

  M model_;
  Neighbourhood<Real, Dim> nb_;
  Vec xs_, us_, a_, acc_x_, acc_u_, grad_;
  FieldId rhos_, d_, acc_rho_, vol_, p_, div_;
};

// Improved Euler: two evaluations, weights 1/2, 1/2.
template <class M>
class Heun final : public ExplicitIntegrator<M> {
 public:
  using ExplicitIntegrator<M>::ExplicitIntegrator;
  using Real = typename M::real_type;
  StepReport step(Particles<Real, M::dim>& P, double dt) override {
    const long w0 = this->nb_.sweeps(), s0 = this->nb_.sorts();
    this->nb_.start_step();
    const Powers p1 = this->rates(P, P.x(), P.u(), P.rho());
    this->accumulate(P, P.u(), Real(1), true);
    this->make_stage(P, P.u(), Real(dt));
    const Powers p2 = this->rates(P, this->xs_, this->us_, this->rhos_);
    this->accumulate(P, this->us_, Real(1), false);
    this->apply_accumulated(P, Real(0.5 * dt));
    return this->report(w0, s0, {0.5 * (p1.kinetic + p2.kinetic), 0.5 * (p1.compression + p2.compression)});
  }
};

// Classical RK4: four evaluations, weights 1/6, 1/3, 1/3, 1/6.
template <class M>
class Rk4 final : public ExplicitIntegrator<M> {
 public:
  using ExplicitIntegrator<M>::ExplicitIntegrator;
  using Real = typename M::real_type;
  StepReport step(Particles<Real, M::dim>& P, double dt) override {
    const long w0 = this->nb_.sweeps(), s0 = this->nb_.sorts();
    this->nb_.start_step();
    Powers sum;
    auto add = [&](const Powers& p, double w) {
      sum.kinetic += w * p.kinetic;
      sum.compression += w * p.compression;
    };
    add(this->rates(P, P.x(), P.u(), P.rho()), 1.0 / 6);
    this->accumulate(P, P.u(), Real(1), true);
    this->make_stage(P, P.u(), Real(0.5 * dt));
    add(this->rates(P, this->xs_, this->us_, this->rhos_), 1.0 / 3);
    this->accumulate(P, this->us_, Real(2), false);
    this->make_stage(P, this->us_, Real(0.5 * dt));
    add(this->rates(P, this->xs_, this->us_, this->rhos_), 1.0 / 3);
    this->accumulate(P, this->us_, Real(2), false);
    this->make_stage(P, this->us_, Real(dt));
    add(this->rates(P, this->xs_, this->us_, this->rhos_), 1.0 / 6);
    this->accumulate(P, this->us_, Real(1), false);
    this->apply_accumulated(P, Real(dt / 6));
    return this->report(w0, s0, sum);
  }
};

// DualSPHysics Symplectic: predictor to the half step with the rates at t_n, corrector with the
// rates at the half step; density by the exact solution of drho/dt = rho * (d/rho)_half.
template <class M>
class Symplectic final : public ExplicitIntegrator<M> {
 public:
  using ExplicitIntegrator<M>::ExplicitIntegrator;
  using Real = typename M::real_type;
  static constexpr int Dim = M::dim;
  StepReport step(Particles<Real, Dim>& P, double dt_d) override {
    const long w0 = this->nb_.sweeps(), s0 = this->nb_.sorts();
    this->nb_.start_step();
    const Real dt = Real(dt_d);
    this->rates(P, P.x(), P.u(), P.rho());
    this->make_stage(P, P.u(), Real(0.5) * dt);  // x, u, rho at n + 1/2
    const Powers ph = this->rates(P, this->xs_, this->us_, this->rhos_);
    const std::size_t n = P.size();
    const auto& C = P;
    const auto xs = C[this->xs_], a = C[this->a_];
    const Real *d = C[this->d_], *rhos = C[this->rhos_];
    const auto x = P[P.x()], u = P[P.u()];
    Real* rho = P[P.rho()];
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        u[k][i] += dt * a[k][i];
        x[k][i] = xs[k][i] + Real(0.5) * dt * u[k][i];
      }
      const Real eps = -(d[i] / rhos[i]) * dt;
      rho[i] *= (Real(2) - eps) / (Real(2) + eps);
    }
    return this->report(w0, s0, ph);
  }
};

}  // namespace

IMPSPH_SCHEME(make_symplectic, Symplectic)
IMPSPH_SCHEME(make_heun, Heun)
IMPSPH_SCHEME(make_rk4, Rk4)

}  // namespace impsph
