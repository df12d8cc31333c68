#pragma once
// The implicit mid-point step (METHOD.md section 2), for either mid-point rule.
//
// Unknowns: the mid-point rates a = du/dt and d = drho/dt. Each iteration builds the mid state
// from the current guess, evaluates the SPH rates there (one sweep) and updates the guess by
// relaxation or Anderson mixing. A converged step's last update takes the unrelaxed rates.
// The solver only changes how the fixed point is found; the mid-point rules are the same.
//
// Residual of particle i, dimensionless in the acoustic energy norm (velocity in units of c0,
// density relative to rho0, both as changes over the step):
//   r_i = dt sqrt( |a*_i - a_i|^2 / c0^2 + (d*_i - d_i)^2 / rho0^2 )
// The step converges when the 95th percentile of r_i is <= tol, the largest r_i <= tol_max, and
// the power residual <= tol_power.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "anderson.hpp"
#include "integrator.hpp"
#include "midpoint.hpp"

namespace impsph {

struct ResidualStats {
  double p95 = 0, max = 0, power = 0;
};

template <class Real, int Dim, class Rule>
class ImpIntegrator final : public Integrator<Real, Dim> {
 public:
  ImpIntegrator(State<Real, Dim>& s, const LinearEos<Real>& eos, const IntegratorSettings& cfg)
      : eos_(eos), cfg_(cfg), nb_(Real(cfg.h), Real(cfg.skin * cfg.h), cfg.cells_per_radius, cfg.rebuild) {
    const std::size_t n = s.n;
    for (auto* f : fields_of(s)) f->resize(n, Real(0));  // the rates start at zero: the first guess
    work_.resize(n);
    for (auto* f : fields_of(s)) nb_.register_field(*f);
    work_.register_with(nb_);
    nb_.register_ids(s.id);
    if (cfg.solver == Solver::anderson)
      anderson_ = std::make_unique<Anderson<Real, Dim>>(n, cfg.anderson_depth, cfg.anderson_damping, nb_);
  }

  std::vector<AlignedVector<Real>*> carried_fields() override {
    std::vector<AlignedVector<Real>*> f;
    for (auto& c : a_) f.push_back(&c);
    f.push_back(&d_);
    return f;
  }

  StepReport step(State<Real, Dim>& s, double dt) override {
    StepReport rep;
    nb_.start_step();
    const long sweeps0 = nb_.sweeps(), sorts0 = nb_.sorts();
    double f = cfg_.alpha;
    double prev = std::numeric_limits<double>::infinity();
    double pending_relax = -1;  // relaxation factor still to apply to (a, d), or -1
    if (anderson_) anderson_->reset();
    const AndersonStats before = anderson_ ? anderson_->stats() : AndersonStats{};
    for (int it = 0; it < cfg_.max_iters; ++it) {
      build_mid_state(s, dt, it, pending_relax);
      pending_relax = -1;
      auto& xs = cfg_.positions == MidPositions::mid ? x_mid_ : s.x;
      nb_.prepare(xs);
      nb_.sweep(xs, u_mid_, vol_, p_mid_, work_.grad, work_.div);
      Powers powers;
      const ResidualStats r = rates_and_residuals(s, dt, powers);
      rep.iters = it + 1;
      if (this->on_iteration) this->on_iteration(it, r.p95);
      // A residual this large means the iterate is no longer a state of the fluid (velocity
      // errors a million times c0): stop instead of iterating on garbage.
      if (!std::isfinite(r.p95) || !std::isfinite(r.max) || r.max > 1e6)
        throw Diverged("fixed-point iteration " + std::to_string(it) + " diverged (largest residual " +
                       std::to_string(r.max) + ")");
      rep.powers = powers;
      rep.residual = r.p95;
      rep.residual_max = r.max;
      rep.residual_power = r.power;
      rep.converged = r.p95 <= cfg_.tol && r.max <= cfg_.tol_max && r.power <= cfg_.tol_power;
      if (rep.converged) {
        // Converged: the last update is unrelaxed, the rates the mid state produced.
        for (int k = 0; k < Dim; ++k) std::swap(a_[k], a_star_[k]);
        std::swap(d_, d_star_);
        break;
      }
      // Otherwise (also after the last allowed iteration) the solver's update: where the map
      // is stiff (|G'| ~ CFL), G(a) is further from the fixed point than the solver's iterate.
      if (anderson_) {
        const Real dtr = Real(dt);
        anderson_->update(a_, d_, a_star_, d_star_, dt / double(eos_.c0), dt / double(eos_.rho0),
                          [&](std::size_t i, Real di) { return Rule::defined(s.rho[i], s.rho[i] + dtr * di); });
      } else {
        if (cfg_.relax == Relaxation::automatic && it > 0 && r.p95 > cfg_.mindec * prev)
          f = cfg_.inc + (1 - cfg_.inc) * f;
        pending_relax = f;  // applied while the next mid state is built
      }
      prev = r.p95;
    }
    if (pending_relax >= 0) relax(Real(pending_relax));  // the last update of an unconverged step
    rep.relax_factor = anderson_ ? 0.0 : f;
    // Unconverged Anderson: its next iterate is an extrapolation nobody evaluated; the best
    // evaluated guess is the one with a known (smallest) residual.
    if (anderson_ && !rep.converged) anderson_->restore_best(a_, d_, dt / double(eos_.c0), dt / double(eos_.rho0));
    if (anderson_) {
      rep.restarts = anderson_->stats().restarts - before.restarts;
      rep.backtracks = anderson_->stats().backtracks - before.backtracks;
    }
    commit(s, dt);
    rep.sweeps = nb_.sweeps() - sweeps0;
    rep.sorts = nb_.sorts() - sorts0;
    return rep;
  }

 private:
  std::vector<AlignedVector<Real>*> fields_of(State<Real, Dim>& s) {
    std::vector<AlignedVector<Real>*> f;
    for (int k = 0; k < Dim; ++k)
      for (auto* v : {&s.x[k], &s.u[k], &x_mid_[k], &u_mid_[k], &a_[k], &a_star_[k]}) f.push_back(v);
    for (auto* v : {&s.rho, &s.m, &rho_mid_, &p_mid_, &vol_, &d_, &d_star_, &resid_}) f.push_back(v);
    return f;
  }

  // u_mid = u_n + dt/2 a, rho_n+1 = rho_n + dt d, the rule's rho_mid and p_mid, V = m / rho_mid,
  // r_mid = r_n + dt/2 u_mid: a batch of particles at a time (the rule is written for batches),
  // then the last n % W one by one. The split depends on n only, not on the thread count.
  // With relax_factor >= 0, first (a, d) <- f (a, d) + (1 - f) (a*, d*), in the same pass.
  void build_mid_state(State<Real, Dim>& s, double dt_d, int it, double relax_factor) {
    using B = xsimd::batch<Real>;
    constexpr std::size_t W = B::size;
    const Real dt = Real(dt_d);
    const std::size_t n = s.n, batches = n / W;
    const auto load_b = [](const AlignedVector<Real>& f, std::size_t i) { return B::load_unaligned(f.data() + i); };
    const auto store_b = [](AlignedVector<Real>& f, std::size_t i, const B& v) { v.store_unaligned(f.data() + i); };
    const auto load_s = [](const AlignedVector<Real>& f, std::size_t i) { return f[i]; };
    const auto store_s = [](AlignedVector<Real>& f, std::size_t i, Real v) { f[i] = v; };
    const bool relaxing = relax_factor >= 0;
    const Real f = Real(relax_factor);
    long long bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad)
    for (long long q = 0; q < (long long)batches; ++q)
      bad += mid_state_at<B>(s, std::size_t(q) * W, dt, relaxing, f, load_b, store_b) ? 0 : 1;
    for (std::size_t i = batches * W; i < n; ++i)
      bad += mid_state_at<Real>(s, i, dt, relaxing, f, load_s, store_s) ? 0 : 1;
    if (bad > 0)
      throw Diverged("fixed-point iteration " + std::to_string(it) + " left the mid-point rule's domain (" +
                     Rule::scheme + ": the mid-point density is not positive)");
  }

  // The mid state of particles [i, i + lanes of T); false if it does not exist for one of them.
  template <class T, class Load, class Store>
  bool mid_state_at(const State<Real, Dim>& s, std::size_t i, Real dt, bool relaxing, Real f, const Load& load,
                    const Store& store) {
    if (relaxing) {
      const T fb(f), gb(Real(1) - f);
      for (int k = 0; k < Dim; ++k) store(a_[k], i, fb * load(a_[k], i) + gb * load(a_star_[k], i));
      store(d_, i, fb * load(d_, i) + gb * load(d_star_, i));
    }
    const T rho = load(s.rho, i), rho1 = rho + T(dt) * load(d_, i);
    const T rho_mid = Rule::density(rho, rho1);
    store(rho_mid_, i, rho_mid);
    store(p_mid_, i, Rule::pressure(eos_, rho, rho1));
    store(vol_, i, load(s.m, i) / rho_mid);
    const T half(Real(0.5) * dt);
    for (int k = 0; k < Dim; ++k) {
      const T u_mid = load(s.u[k], i) + half * load(a_[k], i);
      store(u_mid_[k], i, u_mid);
      if (cfg_.positions == MidPositions::mid) store(x_mid_[k], i, load(s.x[k], i) + half * u_mid);
    }
    return all_of(Rule::defined(rho, rho1));
  }

  // One pass after the sweep: the rates a*, d* of the mid state, its powers, and the residuals.
  ResidualStats rates_and_residuals(const State<Real, Dim>& s, double dt, Powers& powers) {
    const double wa = dt / double(eos_.c0), wd = dt / double(eos_.rho0);
    const std::size_t n = s.n;
    const auto sums = deterministic_sums<4>(n, [&](std::size_t i) {
      model_rates(work_, rho_mid_, i, a_star_, d_star_);
      const std::array<double, 2> pw = particle_powers(work_, u_mid_, vol_, p_mid_, i);
      double r2 = 0, ua = 0;
      for (int k = 0; k < Dim; ++k) {
        const double da = double(a_star_[k][i]) - double(a_[k][i]);
        r2 += wa * wa * da * da;
        ua += double(u_mid_[k][i]) * da;
      }
      const double dd = double(d_star_[i]) - double(d_[i]);
      r2 += wd * wd * dd * dd;
      resid_[i] = Real(std::sqrt(r2));
      const double rm = double(rho_mid_[i]);
      return std::array<double, 4>{pw[0], pw[1],
                                   double(s.m[i]) * (std::fabs(ua) + std::fabs(double(p_mid_[i]) / (rm * rm) * dd)),
                                   std::isfinite(resid_[i]) ? 0.0 : 1.0};
    });
    powers = {sums[0], sums[1]};
    const std::array<double, 1> power{sums[2]};
    const bool all_finite = sums[3] == 0;
    ResidualStats r;
    r.power = dt * power[0] / cfg_.energy_scale;
    if (n == 0) return r;
    // resid_ is scratch of this iteration: select in place.
    const std::size_t rank = std::min(n - 1, std::size_t(std::ceil(0.95 * double(n))) - 1);
    std::nth_element(resid_.begin(), resid_.begin() + long(rank), resid_.end());
    r.p95 = double(resid_[rank]);
    r.max = double(*std::max_element(resid_.begin() + long(rank), resid_.end()));
    // NaN never compares (the selection above may hide it), so it was counted explicitly.
    if (!all_finite) r.max = r.p95 = std::numeric_limits<double>::quiet_NaN();
    return r;
  }

  void relax(Real f) {
    const std::size_t n = d_.size();
    const Real g = Real(1) - f;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) a_[k][i] = f * a_[k][i] + g * a_star_[k][i];
      d_[i] = f * d_[i] + g * d_star_[i];
    }
  }

  // r_n+1 = r_n + dt u_mid, u_n+1 = u_n + dt a, rho_n+1 = rho_n + dt d with the final rates.
  void commit(State<Real, Dim>& s, double dt_d) {
    const Real dt = Real(dt_d), half = Real(0.5) * dt;
    const std::size_t n = s.n;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) {
        const Real um = s.u[k][i] + half * a_[k][i];
        s.x[k][i] += dt * um;
        s.u[k][i] += dt * a_[k][i];
      }
      s.rho[i] += dt * d_[i];
    }
  }

  LinearEos<Real> eos_;
  IntegratorSettings cfg_;
  Neighbourhood<Real, Dim> nb_;
  Vectors<Real, Dim> a_, a_star_, x_mid_, u_mid_;
  AlignedVector<Real> d_, d_star_, rho_mid_, p_mid_, vol_, resid_;
  RateWork<Real, Dim> work_;
  std::unique_ptr<Anderson<Real, Dim>> anderson_;
};

}  // namespace impsph
