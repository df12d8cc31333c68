// Anderson acceleration (type II, Walker & Ni 2011) of a fixed point z = G(z) over K components.
//
// Unknowns are weighted (the problem's weights: the IMP's a by dt/c0, d by dt/rho0) so that the
// least-squares norm is the acoustic energy norm. With f = G(z) - z and the last m differences
// dF, dG of f and G:
//   gamma = argmin |f_k - dF gamma|,   z_k+1 = G_k - dG gamma - (1 - beta) (f_k - dF gamma)
// For a linear map with a skew-adjoint Jacobian (spectrum i beta) this is GMRES on I - J: the
// error falls like B / (1 + sqrt(1 + B^2)) per sweep instead of relaxation's B / sqrt(1 + B^2)
// (B the spectral radius, ~CFL for the IMP).
//
// Passes over the history: two per iteration. The first forms f_k, G_k and the new difference
// column and, chunk by chunk while they are in cache, the dot products (summed in fixed chunks:
// thread-count independent); the second forms z_k+1. The history holds dF and
// dE = dG - (1 - beta) dF (beta is constant while a history lives: a change of the damping
// clears it), so the second pass reads one column per difference, not two. The best iterate is
// one of two buffers of (z, f), not a copy.
//
// Safeguards: the Gram matrix dF^T dF is kept incrementally (one column per iteration); columns are dropped, oldest
// first, while its Jacobi-scaled condition number exceeds 1e12. The best iterate of the step is
// kept: when the residual grows past twice the best, the history restarts from the best iterate
// with the damping halved (down to 1e-3), so the method degrades towards a convergent relaxation
// instead of diverging. An iterate outside the map's domain is pulled back towards the previous
// one by halving.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "impsph/reduce.hpp"
#include "solvers/fixed_point.hpp"
#include "solvers/history_passes.hpp"

namespace impsph {

namespace {

template <class Real>
class Anderson final : public FixedPointSolver<Real> {
 public:
  Anderson(FieldStore<Real>& store, int components, int depth, double damping, bool preconditioned)
      : store_(store), k_(components), m_(depth), beta_(damping), gram_(depth, depth) {
    const auto fields = [&](const std::string& name, Keep keep) {
      std::vector<FieldId> b;
      for (int c = 0; c < k_; ++c) b.push_back(store.add("anderson." + name + "." + std::to_string(c), keep));
      return b;
    };
    const auto alloc = [&](const std::string& name) { return fields(name, Keep::step_history); };
    const auto scratch = [&](const std::string& name) { return fields(name, Keep::scratch); };
    for (int j = 0; j < m_; ++j) dF_.push_back(alloc("dF" + std::to_string(j)));
    for (int j = 0; j < m_; ++j) dE_.push_back(alloc("dE" + std::to_string(j)));
    for (int b = 0; b < 2; ++b) {
      z_[b] = alloc("z" + std::to_string(b));
      f_[b] = alloc("f" + std::to_string(b));
    }
    g_prev_ = alloc("g_prev");
    if (preconditioned) {
      pre_r_ = scratch("pre_r");
      pre_out_ = scratch("pre_out");
    }
  }

  void start(const FixedPointProblem<Real>& problem) override {
    problem_ = problem;
    count_ = 0;
    head_ = 0;
    have_prev_ = false;
    best_ = std::numeric_limits<double>::infinity();
    best_buf_ = -1;
    step_beta_ = beta_;
    since_best_ = 0;
  }

  SolverCounts counts() const override { return counts_; }

  // The best evaluated iterate of the step (unweighted), for a step that did not converge: its
  // next iterate would be an extrapolation nobody evaluated.
  void finish_unconverged(const Block<Real>& z) override {
    if (!std::isfinite(best_) || best_buf_ < 0) return;
    const std::vector<double>& w = problem_.weights;
    const auto zb = ptrs(z_[best_buf_]);
    const long long n = (long long)z.n;
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < n; ++i)
      for (int c = 0; c < k_; ++c) z.c[std::size_t(c)][i] = Real(double(zb[std::size_t(c)][i]) / w[std::size_t(c)]);
  }

  bool update(const Block<Real>& z, const Block<Real>& g_map, int, double) override {
    // Preconditioned, the accelerated map is z + P^-1 (G(z) - z), whose fixed point is G's.
    const Block<Real> g = problem_.precondition && !pre_r_.empty() ? preconditioned_map(z, g_map) : g_map;
    const int slot = head_;
    const bool push = have_prev_;
    // f_k-1 and z_k-1 are in buffer cur_; f_k and z_k go there too (in place) unless it holds
    // the best iterate.
    const int prev = cur_;
    cur_ = best_buf_ == prev ? 1 - prev : prev;
    if (push) {
      count_ = std::min(count_ + 1, m_);
      head_ = (head_ + 1) % m_;
    }
    have_prev_ = true;

    // f_k, G_k (weighted), the new difference column, with the Gram column of the new
    // difference, the right-hand side dF^T f and |f|^2: one pass.
    const std::vector<int> cols = columns();
    const int nc = int(cols.size());
    std::vector<double> dots = summed(store_.comm(), first_pass(z, g, prev, push, slot, cols));
    const double fnorm = std::sqrt(dots.back());
    if (push)
      for (int j = 0; j < nc; ++j) gram_(cols[std::size_t(j)], slot) = gram_(slot, cols[std::size_t(j)]) = dots[std::size_t(j)];
    std::vector<double> rhs(dots.begin() + (push ? nc : 0), dots.begin() + (push ? 2 * nc : nc));

    if (fnorm > 2.0 * best_) {
      // Growth: back to the best iterate, a damped plain step from there, fresh history.
      ++counts_.restarts;
      count_ = 0;
      have_prev_ = false;
      step_beta_ = std::max(0.5 * step_beta_, 1e-3);
      restart_from_best(z);
      keep_in_domain(z);
      return false;
    }
    if (fnorm <= best_) {
      if (fnorm < 0.99 * best_) since_best_ = 0;
      best_ = fnorm;
      best_buf_ = cur_;
    }
    if (++since_best_ > m_) {
      // Stagnation: the history describes a map the iterates have left (the problem is not
      // affine at this scale); start collecting differences afresh from here.
      ++counts_.restarts;
      since_best_ = 0;
      count_ = 0;
    }

    const std::vector<double> gamma = solve(rhs);
    next_iterate(z, columns(), gamma);  // columns() after any drops
    keep_in_domain(z);
    return false;
  }

 private:
  using Fields = std::vector<FieldId>;  // one per component

  std::vector<Real*> ptrs(const Fields& f) const {
    std::vector<Real*> p;
    for (const FieldId id : f) p.push_back(store_.data(id));
    return p;
  }

  // z + P^-1 (g - z), in pre_out_.
  Block<Real> preconditioned_map(const Block<Real>& z, const Block<Real>& g) {
    const Block<Real> r{ptrs(pre_r_), z.n}, out{ptrs(pre_out_), z.n};
    const long long n = (long long)z.n;
    for (int c = 0; c < k_; ++c) {
      const Real *zc = z.c[std::size_t(c)], *gc = g.c[std::size_t(c)];
      Real* rc = r.c[std::size_t(c)];
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < n; ++i) rc[i] = gc[i] - zc[i];
    }
    problem_.precondition(r, out);
    for (int c = 0; c < k_; ++c) {
      const Real* zc = z.c[std::size_t(c)];
      Real* oc = out.c[std::size_t(c)];
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < n; ++i) oc[i] += zc[i];
    }
    return out;
  }

  // Valid history slots, oldest first.
  std::vector<int> columns() const {
    std::vector<int> c;
    for (int k = count_; k >= 1; --k) c.push_back(((head_ - k) % m_ + m_) % m_);
    return c;
  }

  // Writes f_k, z_k (weighted) into buffer cur_, G_k into g_prev_ and, if push, the difference
  // column of ring slot `slot` (from buffer prev and the previous G); returns
  // dots = [dF_j . dF_slot (if push), dF_j . f (j in cols), f . f], summed block by block in a
  // fixed order (thread-count independent); within a block, the history passes' dots() take
  // four columns at a time.
  std::vector<double> first_pass(const Block<Real>& z, const Block<Real>& g, int prev, bool push, int slot,
                                 const std::vector<int>& cols) const {
    const std::vector<double>& w = problem_.weights;
    const int nc = int(cols.size());
    const int nd = (push ? 2 * nc : nc) + 1;
    const double keep = 1.0 - step_beta_;
    const auto fp = ptrs(f_[prev]), f = ptrs(f_[cur_]), zk = ptrs(z_[cur_]), gp = ptrs(g_prev_);
    const auto dslot = ptrs(dF_[std::size_t(slot)]), eslot = ptrs(dE_[std::size_t(slot)]);
    std::vector<std::vector<Real*>> dcols;
    for (int j = 0; j < nc; ++j) dcols.push_back(ptrs(dF_[std::size_t(cols[std::size_t(j)])]));
    const history::Passes<Real>& pass = history::passes<Real>();
    return reduce_in_chunks(
        z.n, std::vector<double>(std::size_t(nd), 0.0),
        [&](std::size_t i0, std::size_t i1, std::vector<double>& s) {
          const std::size_t len = i1 - i0;
          std::vector<const Real*> c(static_cast<std::size_t>(nc));
          std::vector<double> out(static_cast<std::size_t>(2 * nc));
          for (int k = 0; k < k_; ++k) {
            const std::size_t kk = std::size_t(k);
            Real *const fk = f[kk] + i0, *const df = dslot[kk] + i0;
            pass.differences(z.c[kk] + i0, g.c[kk] + i0, fp[kk] + i0, gp[kk] + i0, fk, zk[kk] + i0, df,
                             eslot[kk] + i0, w[kk], keep, push, len);
            // Every column against dF_slot (with push) and f, then f against itself.
            for (int j = 0; j < nc; ++j) c[std::size_t(j)] = dcols[std::size_t(j)][kk] + i0;
            const Real* const against[2] = {fk, df};
            const int nv = push ? 2 : 1;
            pass.dots(c.data(), nc, against, nv, len, out.data());
            for (int j = 0; j < nc; ++j) {
              s[std::size_t((push ? nc : 0) + j)] += out[std::size_t(j)];
              if (push) s[std::size_t(j)] += out[std::size_t(nc + j)];
            }
            double ff;
            pass.dots(&against[0], 1, &against[0], 1, len, &ff);
            s[std::size_t(nd - 1)] += ff;
          }
        },
        [](std::vector<double>& total, const std::vector<double>& s) {
          for (std::size_t k = 0; k < s.size(); ++k) total[k] += s[k];
        });
  }

  // Least squares through the Jacobi-scaled normal equations; drops the oldest columns while
  // ill-conditioned. Returns gamma for columns() after the drops (oldest first).
  std::vector<double> solve(std::vector<double> rhs) {
    while (count_ > 0) {
      const std::vector<int> cols = columns();
      const int nc = int(cols.size());
      Eigen::MatrixXd H(nc, nc);
      Eigen::VectorXd b(nc), s(nc);
      for (int i = 0; i < nc; ++i) {
        const double gii = gram_(cols[std::size_t(i)], cols[std::size_t(i)]);
        s(i) = gii > 0 ? 1.0 / std::sqrt(gii) : 0.0;
      }
      for (int i = 0; i < nc; ++i) {
        b(i) = s(i) * rhs[std::size_t(i)];
        for (int j = 0; j < nc; ++j) H(i, j) = s(i) * gram_(cols[std::size_t(i)], cols[std::size_t(j)]) * s(j);
      }
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H);
      const double lmax = eig.eigenvalues().maxCoeff(), lmin = eig.eigenvalues().minCoeff();
      if (eig.info() == Eigen::Success && lmin > 1e-12 * lmax && lmax > 0) {
        const Eigen::VectorXd y =
            eig.eigenvectors() * ((eig.eigenvectors().transpose() * b).array() / eig.eigenvalues().array()).matrix();
        std::vector<double> coeffs(static_cast<std::size_t>(nc));
        for (int i = 0; i < nc; ++i) coeffs[std::size_t(i)] = s(i) * y(i);
        return coeffs;
      }
      --count_;  // the oldest column goes
      rhs.erase(rhs.begin());
      ++counts_.dropped;
    }
    return {};
  }

  // z = z_best + beta f_best: a damped plain step from the best iterate.
  void restart_from_best(const Block<Real>& z) {
    const std::vector<double>& w = problem_.weights;
    const auto zb = ptrs(z_[best_buf_]), fb = ptrs(f_[best_buf_]);
    const long long n = (long long)z.n;
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < n; ++i)
      for (int c = 0; c < k_; ++c) {
        const double v = double(zb[std::size_t(c)][i]) + step_beta_ * double(fb[std::size_t(c)][i]);
        z.c[std::size_t(c)][i] = Real(v / w[std::size_t(c)]);
      }
  }

  // z_k+1 = G_k - (1 - beta) f_k - dE gamma, unweighted back into z; block by block, one column
  // at a time (axpy loops the compiler vectorises).
  void next_iterate(const Block<Real>& z, const std::vector<int>& cols, const std::vector<double>& gamma) {
    const std::vector<double>& w = problem_.weights;
    const int nc = int(cols.size());
    const double keep = 1.0 - step_beta_;
    const auto gp = ptrs(g_prev_), fp = ptrs(f_[cur_]);
    std::vector<std::vector<Real*>> de;
    for (int j = 0; j < nc; ++j) de.push_back(ptrs(dE_[std::size_t(cols[std::size_t(j)])]));
    std::vector<std::vector<const Real*>> e(static_cast<std::size_t>(k_));  // component c's columns
    for (int c = 0; c < k_; ++c)
      for (int j = 0; j < nc; ++j) e[std::size_t(c)].push_back(de[std::size_t(j)][std::size_t(c)]);
    const history::Passes<Real>& pass = history::passes<Real>();
    const std::size_t n = z.n;
    const long long nchunks = (long long)((n + reduction_chunk - 1) / reduction_chunk);
#pragma omp parallel for schedule(static)
    for (long long ch = 0; ch < nchunks; ++ch) {
      const std::size_t i0 = std::size_t(ch) * reduction_chunk, i1 = std::min(n, i0 + reduction_chunk);
      for (int c = 0; c < k_; ++c) {
        const std::size_t cc = std::size_t(c);
        pass.combination(gp[cc], fp[cc], keep, e[cc].data(), gamma.data(), nc, 1.0 / w[cc], z.c[cc], i0, i1);
      }
    }
  }

  // Halve the step back towards z_k until every entry lies in the map's domain; after 30
  // halvings (a step 1e-9 of the proposal) fall back to z_k itself and clear the history.
  void keep_in_domain(const Block<Real>& z) {
    if (!problem_.outside) return;
    const std::vector<double>& w = problem_.weights;
    const auto zp = ptrs(z_[cur_]);
    const long long n = (long long)z.n;
    for (int halvings = 0; halvings <= 30; ++halvings) {
      if (problem_.outside(z) == 0) return;
      ++counts_.backtracks;
      const bool last = halvings == 30;
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < n; ++i)
        for (int c = 0; c < k_; ++c) {
          const Real z0 = Real(double(zp[std::size_t(c)][i]) / w[std::size_t(c)]);
          Real& zi = z.c[std::size_t(c)][i];
          zi = last ? z0 : z0 + Real(0.5) * (zi - z0);
        }
      if (last) count_ = 0;
    }
  }

  FieldStore<Real>& store_;
  int k_, m_;
  double beta_;
  FixedPointProblem<Real> problem_;
  std::vector<Fields> dF_, dE_;  // ring buffers of differences (weighted): dF, dG - (1 - beta) dF
  std::array<Fields, 2> z_, f_;  // z_k and f_k (weighted) in buffer cur_, the best in best_buf_
  Fields g_prev_;                // G_k (weighted)
  Fields pre_r_, pre_out_;       // preconditioned: G(z) - z, then z + P^-1 (G(z) - z)
  int cur_ = 0, best_buf_ = -1;
  Eigen::MatrixXd gram_;  // dF_i . dF_j, indexed by ring slot
  int count_ = 0, head_ = 0;
  bool have_prev_ = false;
  double best_ = std::numeric_limits<double>::infinity();
  double step_beta_ = 1.0;  // the damping in use this step (halved at every restart)
  int since_best_ = 0;      // iterations since the best residual last fell by 1 %
  SolverCounts counts_;
};

}  // namespace

template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_anderson(const SolverSettings& s, FieldStore<Real>& store,
                                                      int components) {
  return std::make_unique<Anderson<Real>>(store, components, s.anderson_depth, s.anderson_damping,
                                          s.preconditioner != "none");
}

template std::unique_ptr<FixedPointSolver<float>> make_anderson(const SolverSettings&, FieldStore<float>&, int);
template std::unique_ptr<FixedPointSolver<double>> make_anderson(const SolverSettings&, FieldStore<double>&, int);

}  // namespace impsph
