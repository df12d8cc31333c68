#include "preconditioners/acoustic_schur.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <fmt/format.h>

namespace impsph {

namespace {

// A symmetric positive definite band matrix, its lower band row by row (a(i, i - k), k = 0..bw),
// Cholesky-factorised in place.
struct BandCholesky {
  std::size_t n = 0, bw = 0;
  std::vector<double> a;

  double& at(std::size_t i, std::size_t k) { return a[i * (bw + 1) + k]; }
  double at(std::size_t i, std::size_t k) const { return a[i * (bw + 1) + k]; }

  bool factorise() {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t lmin = i >= bw ? i - bw : 0;
      for (std::size_t j = lmin; j < i; ++j) {
        double s = at(i, i - j);
        for (std::size_t l = lmin; l < j; ++l) s -= at(i, i - l) * at(j, j - l);
        at(i, i - j) = s / at(j, 0);
      }
      double d = at(i, 0);
      for (std::size_t l = lmin; l < i; ++l) d -= at(i, i - l) * at(i, i - l);
      if (!(d > 0) || !std::isfinite(d)) return false;
      at(i, 0) = std::sqrt(d);
    }
    return true;
  }

  void solve(double* x) const {
    for (std::size_t i = 0; i < n; ++i) {
      double s = x[i];
      for (std::size_t l = i >= bw ? i - bw : 0; l < i; ++l) s -= at(i, i - l) * x[l];
      x[i] = s / at(i, 0);
    }
    for (std::size_t i = n; i-- > 0;) {
      double s = x[i];
      const std::size_t lmax = std::min(n - 1, i + bw);
      for (std::size_t l = i + 1; l <= lmax; ++l) s -= at(l, l - i) * x[l];
      x[i] = s / at(i, 0);
    }
  }
};

// Particles grouped by a key, sorted by (key, then a tie-break value, then index): the groups are
// members[start[g], start[g + 1]); group_of[i] and the rank within the group pos[i].
struct Groups {
  std::vector<std::uint32_t> members;
  std::vector<std::size_t> start;
  std::vector<std::uint32_t> group_of, pos;
  std::size_t count() const { return start.size() - 1; }
};

template <int Dim>
Groups make_groups(std::size_t n, const std::vector<std::array<long long, Dim>>& key, const std::vector<double>& along) {
  Groups g;
  g.members.resize(n);
  std::iota(g.members.begin(), g.members.end(), 0u);
  std::sort(g.members.begin(), g.members.end(), [&](std::uint32_t a, std::uint32_t b) {
    if (key[a] != key[b]) return key[a] < key[b];
    if (along[a] != along[b]) return along[a] < along[b];
    return a < b;
  });
  g.group_of.resize(n);
  g.pos.resize(n);
  g.start.push_back(0);
  for (std::size_t q = 0; q < n; ++q) {
    if (q > 0 && key[g.members[q]] != key[g.members[q - 1]]) g.start.push_back(q);
    g.group_of[g.members[q]] = std::uint32_t(g.start.size() - 1);
    g.pos[g.members[q]] = std::uint32_t(q - g.start.back());
  }
  g.start.push_back(n);
  return g;
}

}  // namespace

template <class Real, int Dim>
struct AcousticSchur<Real, Dim>::Impl {
  static constexpr double damping = 0.5;  // of each line-Jacobi sweep (undamped, it can diverge)
  static constexpr int aggregate_spacings = 4;

  std::size_t n = 0;
  double theta = 0;
  std::vector<double> vol, inv_rho, mass_diag, inv_c2;  // V, 1/rho, V/(rho c^2), 1/c^2
  std::vector<std::size_t> start;
  std::vector<std::uint32_t> nbr;
  std::vector<std::array<double, Dim>> g;   // G_ij = V_j F r_ij of each pair
  std::vector<std::array<double, Dim>> gd;  // G_ii = sum_j G_ij

  std::array<Groups, Dim> lines;
  std::array<std::vector<BandCholesky>, Dim> blocks;
  Groups aggregates;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> coarse;

  std::vector<double> res, wv, rc, yc, b, y;

  // G_la^k of row l against the members of `groups` group `target`: (rank in group, G_la).
  void row_entries(std::size_t l, const Groups& groups, std::uint32_t target,
                   std::vector<std::pair<std::uint32_t, std::array<double, Dim>>>& out) const {
    out.clear();
    if (groups.group_of[l] == target) out.push_back({groups.pos[l], gd[l]});
    for (std::size_t p = start[l]; p < start[l + 1]; ++p)
      if (groups.group_of[nbr[p]] == target) out.push_back({groups.pos[nbr[p]], g[p]});
  }

  // The rows l whose G_la is not zero for some member a of group `target` (the members and their
  // neighbours), each once, in the order met; seen[l] == target marks the ones already taken.
  void touching_rows(const Groups& groups, std::size_t target, std::vector<std::uint32_t>& rows,
                     std::vector<std::uint32_t>& seen) const {
    rows.clear();
    const auto take = [&](std::uint32_t l) {
      if (seen[l] != std::uint32_t(target)) {
        seen[l] = std::uint32_t(target);
        rows.push_back(l);
      }
    };
    for (std::size_t q = groups.start[target]; q < groups.start[target + 1]; ++q) {
      const std::uint32_t a = groups.members[q];
      take(a);
      for (std::size_t p = start[a]; p < start[a + 1]; ++p) take(nbr[p]);
    }
  }

  double dot(const std::array<double, Dim>& a, const std::array<double, Dim>& b) const {
    double s = 0;
    for (int k = 0; k < Dim; ++k) s += a[std::size_t(k)] * b[std::size_t(k)];
    return s;
  }

  void build_lines(int axis) {
    Groups& L = lines[std::size_t(axis)];
    std::vector<BandCholesky>& B = blocks[std::size_t(axis)];
    B.assign(L.count(), BandCholesky{});
    const long long count = (long long)L.count();
    bool ok = true;
#pragma omp parallel
    {
      std::vector<std::uint32_t> rows, seen(n, UINT32_MAX);
      std::vector<std::pair<std::uint32_t, std::array<double, Dim>>> entries;
#pragma omp for schedule(dynamic, 4) reduction(&& : ok)
      for (long long line = 0; line < count; ++line) {
        BandCholesky& b = B[std::size_t(line)];
        b.n = L.start[std::size_t(line) + 1] - L.start[std::size_t(line)];
        touching_rows(L, std::size_t(line), rows, seen);
        // The band width first, then the sums in the order of the rows (fixed).
        std::size_t bw = 0;
        for (const std::uint32_t l : rows) {
          row_entries(l, L, std::uint32_t(line), entries);
          for (const auto& e1 : entries)
            for (const auto& e2 : entries)
              if (e1.first > e2.first) bw = std::max(bw, std::size_t(e1.first - e2.first));
        }
        b.bw = bw;
        b.a.assign(b.n * (bw + 1), 0.0);
        const double t2 = theta * theta;
        for (const std::uint32_t l : rows) {
          row_entries(l, L, std::uint32_t(line), entries);
          const double w = t2 * vol[l] * inv_rho[l];
          for (const auto& e1 : entries)
            for (const auto& e2 : entries)
              if (e1.first >= e2.first) b.at(e1.first, e1.first - e2.first) += w * dot(e1.second, e2.second);
        }
        for (std::size_t q = 0; q < b.n; ++q) b.at(q, 0) += mass_diag[L.members[L.start[std::size_t(line)] + q]];
        ok = ok && b.factorise();
      }
    }
    if (!ok) throw std::domain_error("acoustic preconditioner: a line block of the Schur complement is not positive definite");
  }

  void build_coarse() {
    const Groups& A = aggregates;
    const long long count = (long long)A.count();
    std::vector<std::vector<std::pair<std::uint32_t, double>>> row_of(A.count());
    const double t2 = theta * theta;
#pragma omp parallel
    {
      std::vector<std::uint32_t> rows, seen(n, UINT32_MAX);
      std::vector<std::pair<std::uint32_t, std::array<double, Dim>>> gp;  // row l of G P: (aggregate, sum)
#pragma omp for schedule(dynamic, 4)
      for (long long a = 0; a < count; ++a) {
        auto& out = row_of[std::size_t(a)];
        touching_rows(A, std::size_t(a), rows, seen);
        for (const std::uint32_t l : rows) {
          gp.clear();
          auto add = [&](std::uint32_t i, const std::array<double, Dim>& v) {
            const std::uint32_t b = A.group_of[i];
            auto it = std::find_if(gp.begin(), gp.end(), [&](const auto& e) { return e.first == b; });
            if (it == gp.end()) {
              gp.push_back({b, v});
            } else {
              for (int k = 0; k < Dim; ++k) it->second[std::size_t(k)] += v[std::size_t(k)];
            }
          };
          add(std::uint32_t(l), gd[l]);
          for (std::size_t p = start[l]; p < start[l + 1]; ++p) add(nbr[p], g[p]);
          const auto self = std::find_if(gp.begin(), gp.end(), [&](const auto& e) { return e.first == std::uint32_t(a); });
          if (self == gp.end()) continue;
          const double w = t2 * vol[l] * inv_rho[l];
          for (const auto& e : gp) {
            const double v = w * dot(self->second, e.second);
            auto it = std::find_if(out.begin(), out.end(), [&](const auto& o) { return o.first == e.first; });
            if (it == out.end()) {
              out.push_back({e.first, v});
            } else {
              it->second += v;
            }
          }
        }
        double mass = 0;
        for (std::size_t q = A.start[std::size_t(a)]; q < A.start[std::size_t(a) + 1]; ++q) mass += mass_diag[A.members[q]];
        auto it = std::find_if(out.begin(), out.end(), [&](const auto& o) { return o.first == std::uint32_t(a); });
        if (it == out.end()) {
          out.push_back({std::uint32_t(a), mass});
        } else {
          it->second += mass;
        }
      }
    }
    std::vector<Eigen::Triplet<double>> t;
    for (std::size_t a = 0; a < A.count(); ++a)
      for (const auto& [b, v] : row_of[a]) t.emplace_back(int(a), int(b), v);
    Eigen::SparseMatrix<double> Kc(int(A.count()), int(A.count()));
    Kc.setFromTriplets(t.begin(), t.end());
    coarse.compute(Kc);
    if (coarse.info() != Eigen::Success)
      throw std::domain_error("acoustic preconditioner: the coarse Schur complement could not be factorised");
  }

  // wv = rho^-1 G x (per component, Dim arrays of n), then y = mass_diag x + theta^2 G^T (V wv).
  void apply_schur(const double* x, double* y) {
    double* w = wv.data();
    const long long nn = (long long)n;
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < nn; ++i) {
      std::array<double, Dim> s{};
      for (int k = 0; k < Dim; ++k) s[std::size_t(k)] = gd[std::size_t(i)][std::size_t(k)] * x[i];
      for (std::size_t p = start[std::size_t(i)]; p < start[std::size_t(i) + 1]; ++p)
        for (int k = 0; k < Dim; ++k) s[std::size_t(k)] += g[p][std::size_t(k)] * x[nbr[p]];
      for (int k = 0; k < Dim; ++k) w[std::size_t(k) * n + std::size_t(i)] = inv_rho[std::size_t(i)] * s[std::size_t(k)];
    }
    const double t2 = theta * theta;
#pragma omp parallel for schedule(static)
    for (long long j = 0; j < nn; ++j) {
      const std::size_t jj = std::size_t(j);
      double self = 0, others = 0;
      for (int k = 0; k < Dim; ++k) self += gd[jj][std::size_t(k)] * w[std::size_t(k) * n + jj];
      for (std::size_t p = start[jj]; p < start[jj + 1]; ++p)
        for (int k = 0; k < Dim; ++k) others += g[p][std::size_t(k)] * w[std::size_t(k) * n + nbr[p]];
      y[j] = mass_diag[jj] * x[j] + t2 * vol[jj] * (self - others);
    }
  }

  // y += damping (block of K over each line)^-1 res.
  void smooth(int axis, double* y) {
    const Groups& L = lines[std::size_t(axis)];
    const std::vector<BandCholesky>& B = blocks[std::size_t(axis)];
    const long long count = (long long)L.count();
#pragma omp parallel
    {
      std::vector<double> buf;
#pragma omp for schedule(dynamic, 8)
      for (long long line = 0; line < count; ++line) {
        const std::size_t b = L.start[std::size_t(line)], e = L.start[std::size_t(line) + 1];
        buf.resize(e - b);
        for (std::size_t q = b; q < e; ++q) buf[q - b] = res[L.members[q]];
        B[std::size_t(line)].solve(buf.data());
        for (std::size_t q = b; q < e; ++q) y[L.members[q]] += damping * buf[q - b];
      }
    }
  }

  void residual(const double* b, const double* y) {
    apply_schur(y, res.data());
    const long long nn = (long long)n;
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < nn; ++i) res[std::size_t(i)] = b[i] - res[std::size_t(i)];
  }

  void coarse_correction(double* y) {
    const Groups& A = aggregates;
    const long long count = (long long)A.count();
#pragma omp parallel for schedule(static)
    for (long long a = 0; a < count; ++a) {
      double s = 0;
      for (std::size_t q = A.start[std::size_t(a)]; q < A.start[std::size_t(a) + 1]; ++q) s += res[A.members[q]];
      rc[std::size_t(a)] = s;
    }
    const Eigen::Map<const Eigen::VectorXd> r(rc.data(), Eigen::Index(rc.size()));
    Eigen::Map<Eigen::VectorXd>(yc.data(), Eigen::Index(yc.size())) = coarse.solve(r);
    const long long nn = (long long)n;
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < nn; ++i) y[i] += yc[A.group_of[std::size_t(i)]];
  }

  // One symmetric cycle from y = 0: lines along each axis, the coarse grid, the lines back.
  void cycle(const double* b, double* y) {
    std::fill(y, y + n, 0.0);
    std::copy(b, b + n, res.begin());
    smooth(0, y);
    for (int axis = 1; axis < Dim; ++axis) {
      residual(b, y);
      smooth(axis, y);
    }
    residual(b, y);
    coarse_correction(y);
    for (int axis = Dim - 1; axis >= 0; --axis) {
      residual(b, y);
      smooth(axis, y);
    }
  }
};

template <class Real, int Dim>
AcousticSchur<Real, Dim>::AcousticSchur() : impl_(std::make_unique<Impl>()) {}
template <class Real, int Dim>
AcousticSchur<Real, Dim>::~AcousticSchur() = default;

template <class Real, int Dim>
std::size_t AcousticSchur<Real, Dim>::size() const {
  return impl_->n;
}
template <class Real, int Dim>
std::size_t AcousticSchur<Real, Dim>::coarse_size() const {
  return impl_->aggregates.start.empty() ? 0 : impl_->aggregates.count();
}

template <class Real, int Dim>
void AcousticSchur<Real, Dim>::assemble(const SchurState<Real, Dim>& s, const NeighbourPairs<Dim>& pairs,
                                        const std::vector<double>& factor) {
  Impl& m = *impl_;
  const std::size_t n = s.n;
  if (n == 0) throw std::invalid_argument("acoustic preconditioner: no particles");
  if (!(s.spacing > 0) || !(s.theta > 0)) throw std::invalid_argument("acoustic preconditioner: spacing and dt must be positive");
  m.n = n;
  m.theta = s.theta;
  m.vol.resize(n);
  m.inv_rho.resize(n);
  m.mass_diag.resize(n);
  m.inv_c2.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double rho = double(s.rho[i]), c2 = s.c2[i];
    if (!(rho > 0) || !std::isfinite(rho))
      throw std::domain_error(fmt::format("acoustic preconditioner: density {} is not positive", rho));
    if (!(c2 > 0) || !std::isfinite(c2))
      throw std::domain_error(fmt::format(
          "acoustic preconditioner: c^2 = dp/drho = {} at density {} is not positive (the EOS has no sound speed there)",
          c2, rho));
    m.vol[i] = double(s.m[i]) / rho;
    m.inv_rho[i] = 1.0 / rho;
    m.inv_c2[i] = 1.0 / c2;
    m.mass_diag[i] = m.vol[i] / (rho * c2);
  }
  m.start = pairs.start;
  m.nbr = pairs.j;
  m.g.resize(pairs.j.size());
  m.gd.resize(n);
  const long long nn = (long long)n;
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < nn; ++i) {
    std::array<double, Dim> d{};
    for (std::size_t p = m.start[std::size_t(i)]; p < m.start[std::size_t(i) + 1]; ++p) {
      const double c = m.vol[m.nbr[p]] * factor[p];
      for (int k = 0; k < Dim; ++k) {
        m.g[p][std::size_t(k)] = c * pairs.r[p][std::size_t(k)];
        d[std::size_t(k)] += m.g[p][std::size_t(k)];
      }
    }
    m.gd[std::size_t(i)] = d;
  }

  // Lines along each axis: particles in the same row of spacing-wide bins across it.
  std::array<double, Dim> lo;
  for (int k = 0; k < Dim; ++k) {
    lo[std::size_t(k)] = double(s.x[k][0]);
    for (std::size_t i = 1; i < n; ++i) lo[std::size_t(k)] = std::min(lo[std::size_t(k)], double(s.x[k][i]));
  }
  const auto bin = [&](int k, std::size_t i, double width) {
    return (long long)std::floor((double(s.x[k][i]) - lo[std::size_t(k)]) / width + 0.5);
  };
  std::vector<std::array<long long, Dim>> key(n);
  std::vector<double> along(n);
  for (int axis = 0; axis < Dim; ++axis) {
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) key[i][std::size_t(k)] = k == axis ? 0 : bin(k, i, s.spacing);
      along[i] = double(s.x[axis][i]);
    }
    m.lines[std::size_t(axis)] = make_groups<Dim>(n, key, along);
  }
  const double width = Impl::aggregate_spacings * s.spacing;
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < Dim; ++k) key[i][std::size_t(k)] = (long long)std::floor((double(s.x[k][i]) - lo[std::size_t(k)]) / width);
    along[i] = 0;
  }
  m.aggregates = make_groups<Dim>(n, key, along);

  for (int axis = 0; axis < Dim; ++axis) m.build_lines(axis);
  m.build_coarse();
  m.res.assign(n, 0.0);
  m.wv.assign(std::size_t(Dim) * n, 0.0);
  m.rc.assign(m.aggregates.count(), 0.0);
  m.yc.assign(m.aggregates.count(), 0.0);
  m.b.assign(n, 0.0);
  m.y.assign(n, 0.0);
  ++setups_;
}

template <class Real, int Dim>
void AcousticSchur<Real, Dim>::apply_schur(const double* x, double* y) {
  impl_->apply_schur(x, y);
}

template <class Real, int Dim>
void AcousticSchur<Real, Dim>::cycle(const double* b, double* y) {
  impl_->cycle(b, y);
}

template <class Real, int Dim>
void AcousticSchur<Real, Dim>::apply(const std::array<const Real*, Dim>& r_u, const Real* r_d,
                                     const std::array<Real*, Dim>& out_u, Real* out_d) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  const std::size_t n = m.n;
  const long long nn = (long long)n;
  std::vector<double>& b = m.b;
  std::vector<double>& y = m.y;
  // b = diag(V/rho) r_d + theta G^T (V r_u)
#pragma omp parallel for schedule(static)
  for (long long j = 0; j < nn; ++j) {
    const std::size_t jj = std::size_t(j);
    double self = 0, others = 0;
    for (int k = 0; k < Dim; ++k) self += m.gd[jj][std::size_t(k)] * double(r_u[k][jj]);
    for (std::size_t p = m.start[jj]; p < m.start[jj + 1]; ++p)
      for (int k = 0; k < Dim; ++k) others += m.g[p][std::size_t(k)] * double(r_u[k][m.nbr[p]]);
    b[jj] = m.vol[jj] * m.inv_rho[jj] * double(r_d[jj]) + m.theta * m.vol[jj] * (self - others);
  }
  m.cycle(b.data(), y.data());
  // dd = y / c^2, da = r_u - theta rho^-1 G y
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < nn; ++i) {
    const std::size_t ii = std::size_t(i);
    std::array<double, Dim> s{};
    for (int k = 0; k < Dim; ++k) s[std::size_t(k)] = m.gd[ii][std::size_t(k)] * y[ii];
    for (std::size_t p = m.start[ii]; p < m.start[ii + 1]; ++p)
      for (int k = 0; k < Dim; ++k) s[std::size_t(k)] += m.g[p][std::size_t(k)] * y[m.nbr[p]];
    for (int k = 0; k < Dim; ++k)
      out_u[k][ii] = Real(double(r_u[k][ii]) - m.theta * m.inv_rho[ii] * s[std::size_t(k)]);
    out_d[ii] = Real(y[ii] * m.inv_c2[ii]);
  }
  ++applies_;
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

template class AcousticSchur<float, 2>;
template class AcousticSchur<float, 3>;
template class AcousticSchur<double, 2>;
template class AcousticSchur<double, 3>;

}  // namespace impsph
