// Jacobian-free Newton-Krylov for z = G(z): Newton on F(z) = G(z) - z, each Newton step
//   solve J_F(z) delta = -F(z) by restarted GMRES(m),   J_F v = (G(z + eps v) - G(z)) / eps - v,
// right-preconditioned when the problem has a preconditioner (flexible GMRES: delta = Z y with
// z_j = P^-1 v_j, so P may change between products, as an inexact cycle does),
// with the Eisenstat-Walker forcing term (choice 2) as the GMRES tolerance, then a backtracking
// line search on |F| along delta that also halves the step until the trial point lies in the
// map's domain (the IMP: every rho_n+1 > 0).
//
// Everything is done in the weighted variables w z (the problem's weights), where the 2-norm is
// the caller's energy norm. Every evaluation of G (a product, a line-search trial) is one sweep of
// the caller; the point the solver returns has been evaluated (update() returns true), so the
// caller does not evaluate it again. The Krylov basis is kept in fields of the store, so a
// re-sort during a product reorders it with everything else. Dot products are summed in fixed
// chunks: results do not depend on the thread count.
//
// Directional differences, not an exact tangent sweep: a tangent of the map needs the derivative
// of the kernel gradient with respect to the positions (the mid-point positions depend on the
// rates), a second evaluator that costs a sweep as well; a difference costs one sweep and, with
// eps = sqrt(eps_machine (1 + |w z|)), is accurate to about sqrt(eps_machine) relative (1e-8 in
// double), far below the forcing terms Newton needs (docs/solver.md has the measurements).
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "solvers/block_ops.hpp"
#include "solvers/fixed_point.hpp"

namespace impsph {

namespace {

// GMRES's least-squares problem of one cycle: the (m + 1) x m Hessenberg matrix H of the Arnoldi
// relation, reduced to triangular form by Givens rotations as its columns come, and the rotated
// right-hand side beta e1, whose last entry is the residual norm.
struct Hessenberg {
  Hessenberg(int m, double beta)
      : m_(std::size_t(m)), h_((m_ + 1) * m_, 0.0), cs_(m_, 0.0), sn_(m_, 0.0), e_(m_ + 1, 0.0) {
    e_[0] = beta;
  }
  double& at(int i, int j) { return h_[std::size_t(i) * m_ + std::size_t(j)]; }
  // |beta e1 - H y| after j columns.
  double residual(int j) const { return e_[std::size_t(j)]; }

  // Column j: the earlier rotations, then the one that zeroes H(j + 1, j).
  void rotate(int j) {
    for (int i = 0; i < j; ++i) {
      const double a = at(i, j), b = at(i + 1, j);
      at(i, j) = cs_[std::size_t(i)] * a + sn_[std::size_t(i)] * b;
      at(i + 1, j) = -sn_[std::size_t(i)] * a + cs_[std::size_t(i)] * b;
    }
    const double a = at(j, j), b = at(j + 1, j);
    const double r = std::hypot(a, b);
    cs_[std::size_t(j)] = r > 0 ? a / r : 1.0;
    sn_[std::size_t(j)] = r > 0 ? b / r : 0.0;
    at(j, j) = r;
    at(j + 1, j) = 0;
    e_[std::size_t(j) + 1] = -sn_[std::size_t(j)] * e_[std::size_t(j)];
    e_[std::size_t(j)] = cs_[std::size_t(j)] * e_[std::size_t(j)];
  }

  // y from the triangular system of the first used columns.
  std::vector<double> solve(int used) {
    std::vector<double> y(std::size_t(used), 0.0);
    for (int i = used - 1; i >= 0; --i) {
      double s = e_[std::size_t(i)];
      for (int k = i + 1; k < used; ++k) s -= at(i, k) * y[std::size_t(k)];
      y[std::size_t(i)] = at(i, i) != 0 ? s / at(i, i) : 0.0;
    }
    return y;
  }

  // The residual's coefficients on the basis v_0..v_used: e rotated back.
  std::vector<double> residual_in_basis(int used) const {
    std::vector<double> coef(std::size_t(used) + 1, 0.0);
    coef[std::size_t(used)] = e_[std::size_t(used)];
    for (int i = used - 1; i >= 0; --i) {
      const double c1 = coef[std::size_t(i)], c2 = coef[std::size_t(i) + 1];
      coef[std::size_t(i)] = cs_[std::size_t(i)] * c1 - sn_[std::size_t(i)] * c2;
      coef[std::size_t(i) + 1] = sn_[std::size_t(i)] * c1 + cs_[std::size_t(i)] * c2;
    }
    return coef;
  }

 private:
  std::size_t m_;
  std::vector<double> h_, cs_, sn_, e_;
};

template <class Real>
class NewtonKrylov final : public FixedPointSolver<Real> {
 public:
  NewtonKrylov(FieldStore<Real>& store, int components, int krylov_dim, bool preconditioned)
      : store_(store), k_(components), m_(krylov_dim) {
    auto alloc = [&](const std::string& name) {
      std::vector<FieldId> b;
      for (int c = 0; c < k_; ++c) b.push_back(store.add("newton." + name + "." + std::to_string(c), Keep::scratch));
      return b;
    };
    for (int j = 0; j <= m_; ++j) basis_.push_back(alloc("v" + std::to_string(j)));
    z0_ = alloc("z0");
    g0_ = alloc("g0");
    step_ = alloc("delta");
    best_ = alloc("best");
    // Flexible GMRES keeps the preconditioned directions beside the Arnoldi basis.
    if (preconditioned) {
      for (int j = 0; j < m_; ++j) zbasis_.push_back(alloc("pz" + std::to_string(j)));
      unweighted_ = alloc("r");
    }
  }

  void start(const FixedPointProblem<Real>& problem) override {
    problem_ = problem;
    prev_norm_ = -1;
    eta_prev_ = eta_first;
  }

  SolverCounts counts() const override { return counts_; }

  bool update(const Block<Real>& z, const Block<Real>& g, int, double) override {
    const std::size_t n = z.n;
    copy_into(z, z0_);
    copy_into(g, g0_);
    const double f0 = norm_f(z, g);
    if (!(f0 > 0)) return false;  // already the fixed point (or nothing to solve)

    // Eisenstat-Walker, choice 2: eta = gamma (|F_k| / |F_k-1|)^2, safeguarded, and never below
    // what the caller's tolerance needs (no oversolving of the last step).
    double eta = eta_first;
    if (prev_norm_ > 0) {
      const double ratio = f0 / prev_norm_;
      eta = ew_gamma * ratio * ratio;
      const double floor_prev = ew_gamma * eta_prev_ * eta_prev_;
      if (floor_prev > 0.1) eta = std::max(eta, floor_prev);
    }
    if (problem_.target_norm > 0) eta = std::max(eta, 0.5 * problem_.target_norm / f0);
    eta = std::min(eta, eta_max);
    eta_prev_ = eta;
    prev_norm_ = f0;

    gmres(z, g, f0, eta, n);

    // Line search along delta from z0: halve into the domain, then until |F| falls enough.
    double lambda = 1.0, best = f0;
    bool have_best = false;
    for (int tries = 0; tries <= max_backtracks; ++tries) {
      set_trial(z, lambda);
      if (problem_.outside && problem_.outside(z) > 0) {
        ++counts_.backtracks;
        lambda *= 0.5;
        continue;
      }
      problem_.evaluate();
      const double f = norm_f(z, g);
      if (std::isfinite(f) && f <= (1 - armijo * lambda) * f0) return true;
      if (std::isfinite(f) && f < best) {
        best = f;
        copy_into(z, best_);
        have_best = true;
      }
      ++counts_.backtracks;
      lambda *= 0.5;
    }
    // No sufficient decrease along this direction (the linear model is poor here): keep the best
    // trial if it improved at all, else stay at z0; either way evaluate where we end.
    ++counts_.restarts;
    copy_from(have_best ? best_ : z0_, z);
    problem_.evaluate();
    return true;
  }

 private:
  using Fields = std::vector<FieldId>;

  // Eisenstat-Walker constants (their choice 2; the first forcing term as PETSc's default).
  static constexpr double eta_first = 0.3, eta_max = 0.9, ew_gamma = 0.9, armijo = 1e-4;
  static constexpr int max_backtracks = 12, max_cycles = 3;

  std::vector<Real*> ptrs(const Fields& f) const {
    std::vector<Real*> p;
    for (const FieldId id : f) p.push_back(store_.data(id));
    return p;
  }

  void copy_into(const Block<Real>& b, const Fields& to) const {
    for (int c = 0; c < k_; ++c) {
      const Real* src = b.c[std::size_t(c)];
      Real* dst = store_.data(to[std::size_t(c)]);
      std::copy(src, src + b.n, dst);
    }
  }
  void copy_from(const Fields& from, const Block<Real>& b) const {
    for (int c = 0; c < k_; ++c) {
      const Real* src = store_.data(from[std::size_t(c)]);
      std::copy(src, src + b.n, b.c[std::size_t(c)]);
    }
  }

  // |w (g - z)|
  double norm_f(const Block<Real>& z, const Block<Real>& g) const {
    const std::vector<double>& w = problem_.weights;
    const double s = reduce_in_chunks(
        z.n, 0.0,
        [&](std::size_t i0, std::size_t i1, double& acc) {
          for (int c = 0; c < k_; ++c) {
            const double wc = w[std::size_t(c)];
            const Real* zc = z.c[std::size_t(c)];
            const Real* gc = g.c[std::size_t(c)];
            double part[8] = {};
            std::size_t i = i0;
            for (; i + 8 <= i1; i += 8)
              for (int l = 0; l < 8; ++l) {
                const double f = wc * (double(gc[i + l]) - double(zc[i + l]));
                part[l] += f * f;
              }
            for (int l = 0; i < i1; ++i, ++l) {
              const double f = wc * (double(gc[i]) - double(zc[i]));
              part[l] += f * f;
            }
            acc += ((part[0] + part[1]) + (part[2] + part[3])) + ((part[4] + part[5]) + (part[6] + part[7]));
          }
        },
        [](double& total, double s) { total += s; });
    return std::sqrt(summed(store_.comm(), s));
  }

  // z = z0 + lambda delta (delta unweighted).
  void set_trial(const Block<Real>& z, double lambda) const {
    const auto z0 = ptrs(z0_), d = ptrs(step_);
    const long long n = (long long)z.n;
    for (int c = 0; c < k_; ++c) {
      Real* zc = z.c[std::size_t(c)];
      const Real *z0c = z0[std::size_t(c)], *dc = d[std::size_t(c)];
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < n; ++i) zc[i] = Real(double(z0c[i]) + lambda * double(dc[i]));
    }
  }

  // out = J_F v in weighted variables: w (G(z0 + eps v / w) - G(z0)) / eps - v, one evaluation.
  // The probe is pulled back into the map's domain by halving eps.
  void jacobian_times(const Block<Real>& z, const Block<Real>& g, const Fields& v, const Fields& out,
                      double znorm) {
    const std::vector<double>& w = problem_.weights;
    const double eps_machine = std::numeric_limits<Real>::epsilon();
    double eps = std::sqrt(eps_machine * (1 + znorm));
    const auto z0 = ptrs(z0_), g0 = ptrs(g0_), vp = ptrs(v), op = ptrs(out);
    const long long n = (long long)z.n;
    for (int halvings = 0;; ++halvings) {
      for (int c = 0; c < k_; ++c) {
        Real* zc = z.c[std::size_t(c)];
        const Real *z0c = z0[std::size_t(c)], *vc = vp[std::size_t(c)];
        const double s = eps / w[std::size_t(c)];
#pragma omp parallel for schedule(static)
        for (long long i = 0; i < n; ++i) zc[i] = Real(double(z0c[i]) + s * double(vc[i]));
      }
      if (!problem_.outside || problem_.outside(z) == 0 || halvings >= 30) break;
      eps *= 0.5;
    }
    problem_.evaluate();
    for (int c = 0; c < k_; ++c) {
      const Real *gc = g.c[std::size_t(c)], *g0c = g0[std::size_t(c)], *vc = vp[std::size_t(c)];
      Real* oc = op[std::size_t(c)];
      const double s = w[std::size_t(c)] / eps;
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < n; ++i) oc[i] = Real(s * (double(gc[i]) - double(g0c[i])) - double(vc[i]));
    }
  }

  bool preconditioned() const { return problem_.precondition && !zbasis_.empty(); }

  // out = w P^-1 (v / w): the preconditioner in the weighted variables.
  void precondition(const Fields& v, const Fields& out, std::size_t n) {
    const std::vector<double>& w = problem_.weights;
    const auto vp = ptrs(v), up = ptrs(unweighted_), op = ptrs(out);
    const long long nn = (long long)n;
    for (int c = 0; c < k_; ++c) {
      const Real* vc = vp[std::size_t(c)];
      Real* uc = up[std::size_t(c)];
      const double inv = 1.0 / w[std::size_t(c)];
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < nn; ++i) uc[i] = Real(double(vc[i]) * inv);
    }
    problem_.precondition(Block<Real>{up, n}, Block<Real>{op, n});
    for (int c = 0; c < k_; ++c) {
      Real* oc = op[std::size_t(c)];
      const double wc = w[std::size_t(c)];
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < nn; ++i) oc[i] = Real(double(oc[i]) * wc);
    }
  }

  // |v|, then v /= |v|.
  double normalise(const Fields& v, std::size_t n) const {
    const auto p = ptrs(v);
    const double nv = std::sqrt(summed(store_.comm(), block_ops::dots<Real>({p}, p, n))[0]);
    if (nv > 0) scale(v, 1.0 / nv, n);
    return nv;
  }
  void scale(const Fields& v, double s, std::size_t n) const {
    for (Real* c : ptrs(v)) {
      const long long m = (long long)n;
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < m; ++i) c[i] = Real(s * double(c[i]));
    }
  }
  // v -= sum_j h_j basis_j
  void subtract(const Fields& v, const std::vector<double>& h, std::size_t n) const {
    std::vector<std::vector<Real*>> bs;
    std::vector<double> minus;
    for (std::size_t j = 0; j < h.size(); ++j) {
      bs.push_back(ptrs(basis_[j]));
      minus.push_back(-h[j]);
    }
    block_ops::add_combination(ptrs(v), bs, minus, n);
  }

  // The weighted norm of z, the scale of the Jacobian's finite-difference probes.
  double weighted_norm(const Fields& v, std::size_t n) const {
    const std::vector<double>& w = problem_.weights;
    const auto p = ptrs(v);
    double s = 0;
    for (int c = 0; c < k_; ++c) {
      const std::vector<Real*> one{p[std::size_t(c)]};
      s += w[std::size_t(c)] * w[std::size_t(c)] * summed(store_.comm(), block_ops::dots<Real>({one}, one, n))[0];
    }
    return std::sqrt(s);
  }

  // The first basis vector: -w F / |F|.
  void first_basis_vector(double f0, std::size_t n) {
    const std::vector<double>& w = problem_.weights;
    const long long nn = (long long)n;
    const auto v0 = ptrs(basis_[0]), z0 = ptrs(z0_), g0 = ptrs(g0_);
    for (int c = 0; c < k_; ++c) {
      const double wc = w[std::size_t(c)];
      Real* vc = v0[std::size_t(c)];
      const Real *zc = z0[std::size_t(c)], *gc = g0[std::size_t(c)];
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < nn; ++i) vc[i] = Real(-wc * (double(gc[i]) - double(zc[i])) / f0);
    }
  }

  // Arnoldi step j with classical Gram-Schmidt, twice (one fused pass of dot products each):
  // basis_[j + 1] from J basis_[j] (or J P^-1 basis_[j]), column j of H; returns |v_j+1| before
  // it is normalised.
  double arnoldi_step(const Block<Real>& z, const Block<Real>& g, int j, double znorm, Hessenberg& H,
                      std::size_t n) {
    const Fields& next = basis_[std::size_t(j) + 1];
    if (preconditioned()) precondition(basis_[std::size_t(j)], zbasis_[std::size_t(j)], n);
    jacobian_times(z, g, preconditioned() ? zbasis_[std::size_t(j)] : basis_[std::size_t(j)], next, znorm);
    ++counts_.krylov;
    std::vector<std::vector<Real*>> prev;
    for (int i = 0; i <= j; ++i) prev.push_back(ptrs(basis_[std::size_t(i)]));
    for (int pass = 0; pass < 2; ++pass) {
      const std::vector<double> h = summed(store_.comm(), block_ops::dots<Real>(prev, ptrs(next), n));
      subtract(next, h, n);
      for (int i = 0; i <= j; ++i) H.at(i, j) += h[std::size_t(i)];
    }
    const double hn = normalise(next, n);
    H.at(j + 1, j) = hn;
    return hn;
  }

  // delta += Z y (flexible: the preconditioned directions), or V y.
  void add_to_step(const std::vector<double>& y, std::size_t n) {
    const std::vector<Fields>& dirs = preconditioned() ? zbasis_ : basis_;
    std::vector<std::vector<Real*>> bs;
    for (std::size_t j = 0; j < y.size(); ++j) bs.push_back(ptrs(dirs[j]));
    block_ops::add_combination(ptrs(step_), bs, y, n);
  }

  // Restart: the residual -F - J delta is sum_j coef_j v_j (Hessenberg::residual_in_basis), built
  // as the new first basis vector from the Arnoldi relation (no extra evaluation) in v_m (free:
  // its old value is among the terms only when used = m, and add_combination reads each element
  // before writing it). Returns its norm.
  double restart_basis(const std::vector<double>& coef, int used, std::size_t n) {
    const Fields& scratch = basis_[std::size_t(m_)];
    std::vector<std::vector<Real*>> bs;
    for (int j = 0; j <= used; ++j) bs.push_back(ptrs(basis_[std::size_t(j)]));
    std::vector<double> c2(coef.begin(), coef.end());
    if (used == m_) {
      c2[std::size_t(m_)] -= 1.0;  // scratch += sum c v - scratch: its own term enters once
      block_ops::add_combination(ptrs(scratch), bs, c2, n);
    } else {
      for (Real* c : ptrs(scratch)) std::fill(c, c + n, Real(0));
      block_ops::add_combination(ptrs(scratch), bs, c2, n);
    }
    for (int c = 0; c < k_; ++c) {
      const Real* src = store_.data(scratch[std::size_t(c)]);
      std::copy(src, src + n, store_.data(basis_[0][std::size_t(c)]));
    }
    return normalise(basis_[0], n);
  }

  // Restarted GMRES(m) for J_F delta = -F in weighted variables, from delta = 0, to
  // |F + J_F delta| <= eta |F|. Leaves the unweighted delta in step_.
  void gmres(const Block<Real>& z, const Block<Real>& g, double f0, double eta, std::size_t n) {
    const double znorm = weighted_norm(z0_, n);
    for (Real* c : ptrs(step_)) std::fill(c, c + n, Real(0));  // delta (weighted) accumulates here
    first_basis_vector(f0, n);
    double beta = f0;
    const double goal = eta * f0;
    for (int cycle = 0; cycle < max_cycles; ++cycle) {
      Hessenberg H(m_, beta);
      int used = 0;
      for (int j = 0; j < m_; ++j) {
        const double hn = arnoldi_step(z, g, j, znorm, H, n);
        H.rotate(j);
        used = j + 1;
        if (std::fabs(H.residual(j + 1)) <= goal || !(hn > 0)) break;
      }
      add_to_step(H.solve(used), n);
      if (std::fabs(H.residual(used)) <= goal || cycle + 1 == max_cycles) break;
      beta = restart_basis(H.residual_in_basis(used), used, n);
      if (!(beta > goal)) break;
    }
    // Back to unweighted variables.
    const std::vector<double>& w = problem_.weights;
    const long long nn = (long long)n;
    const auto d = ptrs(step_);
    for (int c = 0; c < k_; ++c) {
      Real* dc = d[std::size_t(c)];
      const double inv = 1.0 / w[std::size_t(c)];
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < nn; ++i) dc[i] = Real(double(dc[i]) * inv);
    }
    // The probes left z elsewhere: back to z0 for the line search (it sets z itself).
    copy_from(z0_, z);
  }

  FieldStore<Real>& store_;
  int k_, m_;
  FixedPointProblem<Real> problem_;
  std::vector<Fields> basis_, zbasis_;
  Fields z0_, g0_, step_, best_, unweighted_;
  double prev_norm_ = -1, eta_prev_ = eta_first;
  SolverCounts counts_;
};

}  // namespace

template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_newton(const SolverSettings& s, FieldStore<Real>& store,
                                                    int components) {
  return std::make_unique<NewtonKrylov<Real>>(store, components, s.krylov_dim, s.preconditioner != "none");
}

template std::unique_ptr<FixedPointSolver<float>> make_newton(const SolverSettings&, FieldStore<float>&, int);
template std::unique_ptr<FixedPointSolver<double>> make_newton(const SolverSettings&, FieldStore<double>&, int);

}  // namespace impsph
