#pragma once
// Anderson acceleration (type II, Walker & Ni 2011) of the IMP fixed point z = G(z), z = (a, d).
//
// Unknowns are scaled as in the residual (a by dt/c0, d by dt/rho0) so that velocity and density
// rates weigh alike and the least-squares norm is the acoustic energy norm. With f = G(z) - z and
// the last m differences dF, dG of f and G:
//   gamma = argmin |f_k - dF gamma|,   z_k+1 = G_k - dG gamma - (1 - beta) (f_k - dF gamma)
// For the linear acoustic map (skew-adjoint Jacobian, spectrum i beta) this is GMRES on I - J:
// the error falls like B / (1 + sqrt(1 + B^2)) per sweep instead of relaxation's
// B / sqrt(1 + B^2) (B the spectral radius, ~CFL).
//
// Safeguards: the Gram matrix dF^T dF is kept incrementally (one fused pass of dot products per
// iteration, summed in fixed chunks: thread-count independent); columns are dropped, oldest
// first, while its Jacobi-scaled condition number exceeds 1e12. The best iterate of the step is
// kept: when the residual grows past twice the best, the history restarts from the best iterate
// with the damping halved (down to 1e-3), so the method degrades towards a convergent relaxation
// instead of diverging. An iterate outside the mid-point rule's domain (the mid-point density
// not positive) is pulled back towards the previous one by halving.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "neighbourhood.hpp"
#include "state.hpp"

namespace impsph {

struct AndersonStats {
  long restarts = 0;    // history cleared after residual growth
  long dropped = 0;     // columns dropped for conditioning
  long backtracks = 0;  // halvings to stay in the mid-point rule's domain
};

template <class Real, int Dim>
class Anderson {
 public:
  static constexpr int K = Dim + 1;  // components per particle: a_0..a_Dim-1, d

  Anderson(std::size_t n, int depth, double damping, Neighbourhood<Real, Dim>& nb)
      : n_(n), m_(depth), beta_(damping), dF_(std::size_t(depth)), dG_(std::size_t(depth)), gram_(depth, depth) {
    auto alloc = [&](Block& b) {
      for (auto& c : b) {
        c.assign(n, Real(0));
        nb.register_field(c);  // a re-sort mid-step must reorder the history with the particles
      }
    };
    for (auto& b : dF_) alloc(b);
    for (auto& b : dG_) alloc(b);
    alloc(f_prev_);
    alloc(g_prev_);
    alloc(z_prev_);
    alloc(z_best_);
    alloc(f_best_);
  }

  void reset() {
    count_ = 0;
    head_ = 0;
    have_prev_ = false;
    best_ = std::numeric_limits<double>::infinity();
    step_beta_ = beta_;
    since_best_ = 0;
  }

  // The best evaluated iterate of the step (a, d unscaled), for a step that did not converge.
  void restore_best(Vectors<Real, Dim>& a, AlignedVector<Real>& d, double wa, double wd) const {
    if (!std::isfinite(best_)) return;
    const std::array<double, K> w = weights(wa, wd);
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n_; ++i) {
      for (int c = 0; c < Dim; ++c) a[c][i] = Real(double(z_best_[c][i]) / w[c]);
      d[i] = Real(double(z_best_[Dim][i]) / w[Dim]);
    }
  }

  const AndersonStats& stats() const { return stats_; }

  // a, d: the current guess z_k (overwritten with z_k+1); a_star, d_star: G(z_k).
  // valid(i, d_i) says whether particle i's mid state exists for density rate d_i.
  template <class Valid>
  void update(Vectors<Real, Dim>& a, AlignedVector<Real>& d, const Vectors<Real, Dim>& a_star,
              const AlignedVector<Real>& d_star, double wa, double wd, const Valid& valid) {
    const std::array<double, K> w = weights(wa, wd);
    const int slot = head_;
    const bool push = have_prev_;
    // One pass per component: f_k, G_k (scaled), the new difference column, the previous iterate.
    for (int c = 0; c < K; ++c) {
      const Real* zc = c < Dim ? a[c].data() : d.data();
      const Real* gc = c < Dim ? a_star[c].data() : d_star.data();
      Real* fp = f_prev_[c].data();
      Real* gp = g_prev_[c].data();
      Real* zp = z_prev_[c].data();
      Real* df = dF_[slot][c].data();
      Real* dg = dG_[slot][c].data();
      const double wc = w[c];
#pragma omp parallel for simd schedule(static)
      for (std::size_t i = 0; i < n_; ++i) {
        const double z = double(zc[i]) * wc, g = double(gc[i]) * wc, f = g - z;
        if (push) {
          df[i] = Real(f - double(fp[i]));
          dg[i] = Real(g - double(gp[i]));
        }
        fp[i] = Real(f);
        gp[i] = Real(g);
        zp[i] = Real(z);
      }
    }
    if (push) {
      count_ = std::min(count_ + 1, m_);
      head_ = (head_ + 1) % m_;
    }
    have_prev_ = true;

    // Gram column of the new difference and the right-hand side dF^T f, with |f|^2: one pass.
    const std::vector<int> cols = columns();
    const int nc = int(cols.size());
    std::vector<double> dots = multi_dot(nc, push, slot, cols);
    const double fnorm = std::sqrt(dots.back());
    if (push)
      for (int j = 0; j < nc; ++j) gram_(cols[j], slot) = gram_(slot, cols[j]) = dots[std::size_t(j)];
    std::vector<double> rhs(dots.begin() + (push ? nc : 0), dots.begin() + (push ? 2 * nc : nc));

    if (fnorm > 2.0 * best_) {
      // Growth: back to the best iterate, a damped plain step from there, fresh history.
      ++stats_.restarts;
      count_ = 0;
      have_prev_ = false;
      step_beta_ = std::max(0.5 * step_beta_, 1e-3);
      restart_from_best(a, d, w);
      keep_in_domain(a, d, w, valid);
      return;
    }
    if (fnorm <= best_) {
      if (fnorm < 0.99 * best_) since_best_ = 0;
      best_ = fnorm;
      copy_block(z_prev_, z_best_);
      copy_block(f_prev_, f_best_);
    }
    if (++since_best_ > m_) {
      // Stagnation: the history describes a map the iterates have left (the problem is not
      // affine at this scale); start collecting differences afresh from here.
      ++stats_.restarts;
      since_best_ = 0;
      count_ = 0;
    }

    std::vector<double> gamma = solve(rhs);
    const std::vector<int> used = columns();  // after any drops
    next_iterate(a, d, w, used, gamma);
    keep_in_domain(a, d, w, valid);
  }

 private:
  using Block = std::array<AlignedVector<Real>, K>;

  static std::array<double, K> weights(double wa, double wd) {
    std::array<double, K> w;
    for (int c = 0; c < Dim; ++c) w[c] = wa;
    w[Dim] = wd;
    return w;
  }

  // Valid history slots, oldest first.
  std::vector<int> columns() const {
    std::vector<int> c;
    for (int k = count_; k >= 1; --k) c.push_back(((head_ - k) % m_ + m_) % m_);
    return c;
  }

  static constexpr std::size_t chunk = 2048;  // particles per block: the block's columns stay in cache

  // dots = [dF_j . dF_slot (if push), dF_j . f (j in cols), f . f], summed block by block in a
  // fixed order (thread-count independent); within a block one column at a time, so every inner
  // loop is a plain dot product the compiler vectorises.
  std::vector<double> multi_dot(int nc, bool push, int slot, const std::vector<int>& cols) const {
    const int nd = (push ? 2 * nc : nc) + 1;
    const long long nchunks = (long long)((n_ + chunk - 1) / chunk);
    std::vector<double> part(std::size_t(nchunks) * std::size_t(nd), 0.0);
#pragma omp parallel for schedule(static)
    for (long long ch = 0; ch < nchunks; ++ch) {
      double* s = &part[std::size_t(ch) * std::size_t(nd)];
      const std::size_t i0 = std::size_t(ch) * chunk, len = std::min(n_, i0 + chunk) - i0;
      for (int c = 0; c < K; ++c) {
        const Real* f = f_prev_[c].data() + i0;
        s[nd - 1] += dot(f, f, len);
        for (int j = 0; j < nc; ++j) {
          const Real* fj = dF_[std::size_t(cols[std::size_t(j)])][c].data() + i0;
          if (push) s[j] += dot(fj, dF_[std::size_t(slot)][c].data() + i0, len);
          s[(push ? nc : 0) + j] += dot(fj, f, len);
        }
      }
    }
    std::vector<double> total(std::size_t(nd), 0.0);
    for (long long ch = 0; ch < nchunks; ++ch)
      for (int k = 0; k < nd; ++k) total[std::size_t(k)] += part[std::size_t(ch) * std::size_t(nd) + std::size_t(k)];
    return total;
  }

  // Eight interleaved partial sums combined pairwise: an association fixed in the source, which
  // the compiler vectorises without changing (an omp simd reduction lets every build choose its
  // own, and the sanitizer build chose differently from Release).
  static double dot(const Real* a, const Real* b, std::size_t n) {
    double s[8] = {};
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8)
      for (int l = 0; l < 8; ++l) s[l] += double(a[i + l]) * double(b[i + l]);
    for (int l = 0; i < n; ++i, ++l) s[l] += double(a[i]) * double(b[i]);
    return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
  }

  // Least squares through the Jacobi-scaled normal equations; drops the oldest columns while
  // ill-conditioned. Returns gamma for columns() after the drops (oldest first).
  std::vector<double> solve(std::vector<double> rhs) {
    while (count_ > 0) {
      const std::vector<int> cols = columns();
      const int nc = int(cols.size());
      Eigen::MatrixXd H(nc, nc);
      Eigen::VectorXd b(nc), s(nc);
      for (int i = 0; i < nc; ++i) s(i) = gram_(cols[i], cols[i]) > 0 ? 1.0 / std::sqrt(gram_(cols[i], cols[i])) : 0.0;
      for (int i = 0; i < nc; ++i) {
        b(i) = s(i) * rhs[std::size_t(i)];
        for (int j = 0; j < nc; ++j) H(i, j) = s(i) * gram_(cols[i], cols[j]) * s(j);
      }
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H);
      const double lmax = eig.eigenvalues().maxCoeff(), lmin = eig.eigenvalues().minCoeff();
      if (eig.info() == Eigen::Success && lmin > 1e-12 * lmax && lmax > 0) {
        const Eigen::VectorXd y = eig.eigenvectors() * ((eig.eigenvectors().transpose() * b).array() /
                                                        eig.eigenvalues().array()).matrix();
        std::vector<double> coeffs(static_cast<std::size_t>(nc));
        for (int i = 0; i < nc; ++i) coeffs[std::size_t(i)] = s(i) * y(i);
        return coeffs;
      }
      --count_;  // the oldest column goes
      rhs.erase(rhs.begin());
      ++stats_.dropped;
    }
    return {};
  }

  void copy_block(const Block& from, Block& to) const {
    for (int c = 0; c < K; ++c) {
      const Real* src = from[c].data();
      Real* dst = to[c].data();
#pragma omp parallel for simd schedule(static)
      for (std::size_t i = 0; i < n_; ++i) dst[i] = src[i];
    }
  }

  // z = z_best + beta f_best: a damped plain step from the best iterate.
  void restart_from_best(Vectors<Real, Dim>& a, AlignedVector<Real>& d, const std::array<double, K>& w) {
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n_; ++i)
      for (int c = 0; c < K; ++c) {
        const double z = double(z_best_[c][i]) + step_beta_ * double(f_best_[c][i]);
        if (c < Dim)
          a[c][i] = Real(z / w[c]);
        else
          d[i] = Real(z / w[c]);
      }
  }

  // z_k+1 = G_k - dG gamma - (1 - beta)(f_k - dF gamma), unscaled back into a, d; block by block,
  // one column at a time (axpy loops the compiler vectorises).
  void next_iterate(Vectors<Real, Dim>& a, AlignedVector<Real>& d, const std::array<double, K>& w,
                    const std::vector<int>& cols, const std::vector<double>& gamma) {
    const int nc = int(cols.size());
    const double keep = 1.0 - step_beta_;
    const long long nchunks = (long long)((n_ + chunk - 1) / chunk);
#pragma omp parallel for schedule(static)
    for (long long ch = 0; ch < nchunks; ++ch) {
      const std::size_t i0 = std::size_t(ch) * chunk, len = std::min(n_, i0 + chunk) - i0;
      double z[chunk];
      for (int c = 0; c < K; ++c) {
        const Real* g = g_prev_[c].data() + i0;
        const Real* f = f_prev_[c].data() + i0;
        for (std::size_t i = 0; i < len; ++i) z[i] = double(g[i]) - keep * double(f[i]);
        for (int j = 0; j < nc; ++j) {
          const std::size_t col = std::size_t(cols[std::size_t(j)]);
          const Real* dg = dG_[col][c].data() + i0;
          const Real* df = dF_[col][c].data() + i0;
          const double gj = gamma[std::size_t(j)];
#pragma omp simd
          for (std::size_t i = 0; i < len; ++i) z[i] -= gj * (double(dg[i]) - keep * double(df[i]));
        }
        Real* out = (c < Dim ? a[c].data() : d.data()) + i0;
        const double inv_w = 1.0 / w[c];
        for (std::size_t i = 0; i < len; ++i) out[i] = Real(z[i] * inv_w);
      }
    }
  }

  // Halve the step back towards z_k until every particle's mid state exists; after 30 halvings
  // (a step 1e-9 of the proposal) fall back to z_k itself and clear the history.
  template <class Valid>
  void keep_in_domain(Vectors<Real, Dim>& a, AlignedVector<Real>& d, const std::array<double, K>& w,
                      const Valid& valid) {
    for (int halvings = 0; halvings <= 30; ++halvings) {
      long long bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad)
      for (std::size_t i = 0; i < n_; ++i) bad += valid(i, d[i]) ? 0 : 1;
      if (bad == 0) return;
      ++stats_.backtracks;
      const bool last = halvings == 30;
#pragma omp parallel for schedule(static)
      for (std::size_t i = 0; i < n_; ++i) {
        for (int c = 0; c < Dim; ++c) {
          const Real z0 = Real(double(z_prev_[c][i]) / w[c]);
          a[c][i] = last ? z0 : z0 + Real(0.5) * (a[c][i] - z0);
        }
        const Real z0 = Real(double(z_prev_[Dim][i]) / w[Dim]);
        d[i] = last ? z0 : z0 + Real(0.5) * (d[i] - z0);
      }
      if (last) count_ = 0;
    }
  }

  std::size_t n_;
  int m_;
  double beta_;
  std::vector<Block> dF_, dG_;  // ring buffers of differences (scaled)
  Block f_prev_, g_prev_, z_prev_, z_best_, f_best_;
  Eigen::MatrixXd gram_;  // dF_i . dF_j, indexed by ring slot
  int count_ = 0, head_ = 0;
  bool have_prev_ = false;
  double best_ = std::numeric_limits<double>::infinity();
  double step_beta_ = 1.0;  // the damping in use this step (halved at every restart)
  int since_best_ = 0;      // iterations since the best residual last fell by 1 %
  AndersonStats stats_;
};

}  // namespace impsph
