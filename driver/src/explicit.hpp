#pragma once
// Explicit baselines users compare with: the DualSPHysics "Symplectic" (position-Verlet
// predictor-corrector), improved Euler (Heun) and classical RK4. All conditionally stable.
#include <array>
#include <string>

#include "integrator.hpp"

namespace impsph {

template <class Real, int Dim>
class ExplicitIntegrator : public Integrator<Real, Dim> {
 public:
  using Vec = Vectors<Real, Dim>;

  ExplicitIntegrator(State<Real, Dim>& s, const LinearEos<Real>& eos, const IntegratorSettings& cfg)
      : eos_(eos), nb_(Real(cfg.h), Real(cfg.skin * cfg.h), cfg.cells_per_radius, cfg.rebuild) {
    const std::size_t n = s.n;
    auto reg = [&](AlignedVector<Real>& f, bool resize) {
      if (resize) f.assign(n, Real(0));
      nb_.register_field(f);
    };
    for (int k = 0; k < Dim; ++k) {
      reg(s.x[k], false);
      reg(s.u[k], false);
      for (auto* v : {&xs_[k], &us_[k], &a_[k], &acc_x_[k], &acc_u_[k]}) reg(*v, true);
    }
    reg(s.rho, false);
    reg(s.m, false);
    for (auto* v : {&rhos_, &d_, &acc_rho_, &vol_, &p_}) reg(*v, true);
    work_.resize(n);
    work_.register_with(nb_);
    nb_.register_ids(s.id);
  }

 protected:
  // Rates a_, d_ at (x, u, rho) with V = m/rho and p = p(rho).
  Powers rates(State<Real, Dim>& s, Vec& x, const Vec& u, const AlignedVector<Real>& rho) {
    const std::size_t n = s.n;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      vol_[i] = s.m[i] / rho[i];
      p_[i] = eos_.pressure(rho[i]);
    }
    nb_.prepare(x);
    return pressure_rates(nb_, x, u, rho, vol_, p_, work_, a_, d_);
  }

  // Stage state y_s = y_n + c (x-rate, a_, d_), where the x-rate is the velocity u_rate.
  void make_stage(const State<Real, Dim>& s, const Vec& u_rate, Real c) {
    const std::size_t n = s.n;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        xs_[k][i] = s.x[k][i] + c * u_rate[k][i];
        us_[k][i] = s.u[k][i] + c * a_[k][i];
      }
      rhos_[i] = s.rho[i] + c * d_[i];
    }
    check_physical<Real, Dim>(xs_, us_, rhos_, "intermediate stage");
  }

  // acc += w * (x-rate, a_, d_); with w = 0 it starts the sums.
  void accumulate(const Vec& u_rate, Real w, bool first) {
    const std::size_t n = d_.size();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        acc_x_[k][i] = (first ? Real(0) : acc_x_[k][i]) + w * u_rate[k][i];
        acc_u_[k][i] = (first ? Real(0) : acc_u_[k][i]) + w * a_[k][i];
      }
      acc_rho_[i] = (first ? Real(0) : acc_rho_[i]) + w * d_[i];
    }
  }

  void apply_accumulated(State<Real, Dim>& s, Real c) {
    const std::size_t n = s.n;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        s.x[k][i] += c * acc_x_[k][i];
        s.u[k][i] += c * acc_u_[k][i];
      }
      s.rho[i] += c * acc_rho_[i];
    }
  }

  StepReport report(long sweeps0, long sorts0, Powers p) const {
    StepReport r;
    r.sweeps = nb_.sweeps() - sweeps0;
    r.sorts = nb_.sorts() - sorts0;
    r.powers = p;
    return r;
  }

  LinearEos<Real> eos_;
  Neighbourhood<Real, Dim> nb_;
  Vec xs_, us_, a_, acc_x_, acc_u_;
  AlignedVector<Real> rhos_, d_, acc_rho_, vol_, p_;
  RateWork<Real, Dim> work_;
};

// Improved Euler: two evaluations, weights 1/2, 1/2.
template <class Real, int Dim>
class HeunIntegrator final : public ExplicitIntegrator<Real, Dim> {
 public:
  using ExplicitIntegrator<Real, Dim>::ExplicitIntegrator;
  StepReport step(State<Real, Dim>& s, double dt) override {
    const long w0 = this->nb_.sweeps(), s0 = this->nb_.sorts();
    this->nb_.start_step();
    const Powers p1 = this->rates(s, s.x, s.u, s.rho);
    this->accumulate(s.u, Real(1), true);
    this->make_stage(s, s.u, Real(dt));
    const Powers p2 = this->rates(s, this->xs_, this->us_, this->rhos_);
    this->accumulate(this->us_, Real(1), false);
    this->apply_accumulated(s, Real(0.5 * dt));
    return this->report(w0, s0, {0.5 * (p1.kinetic + p2.kinetic), 0.5 * (p1.compression + p2.compression)});
  }
};

// Classical RK4: four evaluations, weights 1/6, 1/3, 1/3, 1/6.
template <class Real, int Dim>
class Rk4Integrator final : public ExplicitIntegrator<Real, Dim> {
 public:
  using ExplicitIntegrator<Real, Dim>::ExplicitIntegrator;
  StepReport step(State<Real, Dim>& s, double dt) override {
    const long w0 = this->nb_.sweeps(), s0 = this->nb_.sorts();
    this->nb_.start_step();
    Powers sum;
    auto add = [&](const Powers& p, double w) {
      sum.kinetic += w * p.kinetic;
      sum.compression += w * p.compression;
    };
    add(this->rates(s, s.x, s.u, s.rho), 1.0 / 6);
    this->accumulate(s.u, Real(1), true);
    this->make_stage(s, s.u, Real(0.5 * dt));
    add(this->rates(s, this->xs_, this->us_, this->rhos_), 1.0 / 3);
    this->accumulate(this->us_, Real(2), false);
    this->make_stage(s, this->us_, Real(0.5 * dt));
    add(this->rates(s, this->xs_, this->us_, this->rhos_), 1.0 / 3);
    this->accumulate(this->us_, Real(2), false);
    this->make_stage(s, this->us_, Real(dt));
    add(this->rates(s, this->xs_, this->us_, this->rhos_), 1.0 / 6);
    this->accumulate(this->us_, Real(1), false);
    this->apply_accumulated(s, Real(dt / 6));
    return this->report(w0, s0, sum);
  }
};

// DualSPHysics Symplectic: predictor to the half step with the rates at t_n, corrector with the
// rates at the half step; density by the exact solution of drho/dt = rho * (d/rho)_half.
template <class Real, int Dim>
class SymplecticIntegrator final : public ExplicitIntegrator<Real, Dim> {
 public:
  using ExplicitIntegrator<Real, Dim>::ExplicitIntegrator;
  StepReport step(State<Real, Dim>& s, double dt_d) override {
    const long w0 = this->nb_.sweeps(), s0 = this->nb_.sorts();
    this->nb_.start_step();
    const Real dt = Real(dt_d);
    this->rates(s, s.x, s.u, s.rho);
    this->make_stage(s, s.u, Real(0.5) * dt);  // x, u, rho at n + 1/2
    const Powers ph = this->rates(s, this->xs_, this->us_, this->rhos_);
    const std::size_t n = s.n;
    auto& xs = this->xs_;
    auto& a = this->a_;
    auto& d = this->d_;
    auto& rhos = this->rhos_;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        s.u[k][i] += dt * a[k][i];
        s.x[k][i] = xs[k][i] + Real(0.5) * dt * s.u[k][i];
      }
      const Real eps = -(d[i] / rhos[i]) * dt;
      s.rho[i] *= (Real(2) - eps) / (Real(2) + eps);
    }
    return this->report(w0, s0, ph);
  }
};

}  // namespace impsph
