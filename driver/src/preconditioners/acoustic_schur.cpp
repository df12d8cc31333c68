#include "preconditioners/acoustic_schur.hpp"
#include "preconditioners/line_block.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <fmt/format.h>

namespace impsph {

namespace {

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
  // Of each line-Jacobi sweep: a line couples to the lines within two supports across it, about
  // 8 in 2D and 50 in 3D, so the block Jacobi iteration needs more damping in 3D (docs/solver.md,
  // "The line damping").
  static constexpr double damping = Dim == 2 ? 0.5 : 0.3;
  static constexpr int aggregate_spacings = 4;

  std::size_t n = 0;
  double theta = 0;
  std::vector<double> vol, inv_rho, mass_diag, inv_c2;  // V, 1/rho, V/(rho c^2), 1/c^2
  std::vector<std::size_t> start;
  std::vector<std::uint32_t> nbr;
  std::vector<std::array<double, Dim>> g;   // G_ij = V_j F r_ij of each pair
  std::vector<std::array<double, Dim>> gd;  // G_ii = sum_j G_ij

  std::array<Groups, Dim> lines;
  std::array<std::vector<LineBlock>, Dim> blocks;
  Groups aggregates;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> coarse;

  std::vector<double> res, wv, rc, yc, b, y;

  // Row l of G (its diagonal and its pairs) with its columns' groups: entries sorted by (group,
  // rank in group), so that each group's part of a row is one segment; and, per group, the
  // segments that fall in it, in row order (the order every sum below runs in).
  struct RowSegments {
    std::vector<std::size_t> row_start;          // row l's entries: [row_start[l], row_start[l + 1])
    std::vector<std::uint32_t> group, rank;      // of each entry's column
    std::vector<std::array<double, Dim>> value;  // G_la of each entry
    std::vector<std::size_t> seg_start;          // group g's segments: [seg_start[g], seg_start[g + 1])
    std::vector<std::uint32_t> seg_row;
    std::vector<std::size_t> seg_begin, seg_end;  // entries of the segment
  };

  // The set-up runs every step: its buffers keep their memory from one step to the next (a fresh
  // allocation of this size is a fresh mapping, and its page faults cost as much as the sorts).
  RowSegments line_segments, aggregate_segments;
  std::vector<std::uint32_t> ordinal;
  std::vector<std::array<double, Dim>> seg_sum;
  std::vector<std::size_t> row_seg_start, row_seg, fill;
  std::vector<std::vector<std::pair<std::uint32_t, double>>> coarse_rows;
  std::vector<Eigen::Triplet<double>> triplets;

  void segments(const Groups& groups, RowSegments& r) {
    r.row_start.resize(n + 1);
    r.row_start[0] = 0;
    for (std::size_t l = 0; l < n; ++l) r.row_start[l + 1] = r.row_start[l] + 1 + (start[l + 1] - start[l]);
    const std::size_t ne = r.row_start[n];
    resize_for_refill(r.group, ne);
    resize_for_refill(r.rank, ne);
    resize_for_refill(r.value, ne);
    // A particle's place in the groups' order (group, then rank): sorting a row's entries by it
    // orders them by (group, rank). Each sorts as one integer with its entry index below it.
    ordinal.resize(n);
    for (std::size_t i = 0; i < n; ++i) ordinal[i] = std::uint32_t(groups.start[groups.group_of[i]] + groups.pos[i]);
    const long long nn = (long long)n;
#pragma omp parallel
    {
      std::vector<std::uint64_t> order;  // ordinal << 32 | pair index (0: the diagonal)
#pragma omp for schedule(static)
      for (long long l = 0; l < nn; ++l) {
        const std::size_t ll = std::size_t(l), first = start[ll], count = start[ll + 1] - first;
        order.resize(count + 1);
        order[0] = std::uint64_t(ordinal[ll]) << 32;
        for (std::size_t p = 0; p < count; ++p) order[p + 1] = (std::uint64_t(ordinal[nbr[first + p]]) << 32) | (p + 1);
        std::sort(order.begin(), order.end());
        std::size_t e = r.row_start[ll];
        for (const std::uint64_t key : order) {
          const std::uint32_t q = std::uint32_t(key), column = q == 0 ? std::uint32_t(ll) : nbr[first + q - 1];
          r.group[e] = groups.group_of[column];
          r.rank[e] = groups.pos[column];
          r.value[e++] = q == 0 ? gd[ll] : g[first + q - 1];
        }
      }
    }
    // Segments: counted per group, then filled in row order (serial: a few per row).
    r.seg_start.assign(groups.count() + 1, 0);
    for (std::size_t l = 0; l < n; ++l)
      for (std::size_t e = r.row_start[l]; e < r.row_start[l + 1]; ++e)
        if (e == r.row_start[l] || r.group[e] != r.group[e - 1]) ++r.seg_start[r.group[e] + 1];
    for (std::size_t q = 0; q < groups.count(); ++q) r.seg_start[q + 1] += r.seg_start[q];
    const std::size_t ns = r.seg_start.back();
    resize_for_refill(r.seg_row, ns);
    resize_for_refill(r.seg_begin, ns);
    resize_for_refill(r.seg_end, ns);
    fill.assign(r.seg_start.begin(), r.seg_start.end() - 1);
    for (std::size_t l = 0; l < n; ++l)
      for (std::size_t e = r.row_start[l]; e < r.row_start[l + 1];) {
        std::size_t f = e;
        while (f < r.row_start[l + 1] && r.group[f] == r.group[e]) ++f;
        const std::size_t at = fill[r.group[e]]++;
        r.seg_row[at] = std::uint32_t(l);
        r.seg_begin[at] = e;
        r.seg_end[at] = f;
        e = f;
      }
  }

  double dot(const std::array<double, Dim>& a, const std::array<double, Dim>& b) const {
    double s = 0;
    for (int k = 0; k < Dim; ++k) s += a[std::size_t(k)] * b[std::size_t(k)];
    return s;
  }

  // Each line's block of K: diag(V / (rho c^2)) + theta^2 sum_l (V/rho)_l G_l.^T G_l. over the
  // rows' segments in the line, factorised. A periodic line closes on itself: a row near its ends
  // has entries at both, whose couplings would widen the band to the whole line (a dense
  // factorisation: 16M flops a line at nx 256). A segment's entries are split into parts where
  // their ranks jump by more than half the line (and more than 8); pairs within a part go to the
  // band, pairs across parts to the seam couplings (LineBlock).
  void build_lines(int axis) {
    const Groups& L = lines[std::size_t(axis)];
    std::vector<LineBlock>& B = blocks[std::size_t(axis)];
    B.resize(L.count());
    RowSegments& r = line_segments;
    segments(L, r);
    const long long count = (long long)L.count();
    const double t2 = theta * theta;
    bool ok = true;
#pragma omp parallel for schedule(dynamic, 4) reduction(&& : ok)
    for (long long line = 0; line < count; ++line) {
      const std::size_t ln = std::size_t(line);
      LineBlock& block = B[ln];
      BandCholesky& b = block.band;
      b.n = L.start[ln + 1] - L.start[ln];
      const std::uint32_t jump = std::uint32_t(std::max<std::size_t>(8, b.n / 2));
      // The end of the part that starts at entry first of a segment ending at end.
      const auto part_end = [&](std::size_t first, std::size_t end) {
        std::size_t e = first + 1;
        while (e < end && r.rank[e] - r.rank[e - 1] <= jump) ++e;
        return e;
      };
      std::size_t bw = 0;
      block.seam.clear();
      for (std::size_t q = r.seg_start[ln]; q < r.seg_start[ln + 1]; ++q) {
        const std::size_t e0 = r.seg_begin[q], e1 = r.seg_end[q];
        for (std::size_t first = e0; first < e1;) {
          const std::size_t end = part_end(first, e1);
          bw = std::max(bw, std::size_t(r.rank[end - 1] - r.rank[first]));
          if (first != e0 || end != e1)
            for (std::size_t e = first; e < end; ++e) block.seam.push_back(r.rank[e]);
          first = end;
        }
      }
      std::sort(block.seam.begin(), block.seam.end());
      block.seam.erase(std::unique(block.seam.begin(), block.seam.end()), block.seam.end());
      const auto seam_index = [&](std::uint32_t rank) {
        return Eigen::Index(std::lower_bound(block.seam.begin(), block.seam.end(), rank) - block.seam.begin());
      };
      block.S.setZero(Eigen::Index(block.seam.size()), Eigen::Index(block.seam.size()));
      b.bw = bw;
      b.a.assign(b.n * (bw + 1), 0.0);
      for (std::size_t q = r.seg_start[ln]; q < r.seg_start[ln + 1]; ++q) {
        const std::uint32_t l = r.seg_row[q];
        const double w = t2 * vol[l] * inv_rho[l];
        const std::size_t e0 = r.seg_begin[q], e1 = r.seg_end[q];
        for (std::size_t first = e0; first < e1;) {
          const std::size_t end = part_end(first, e1);
          for (std::size_t a = first; a < end; ++a) {
            for (std::size_t c = first; c <= a; ++c) b.at(r.rank[a], r.rank[a] - r.rank[c]) += w * dot(r.value[a], r.value[c]);
            for (std::size_t c = e0; c < first; ++c) {  // across the seam, with the earlier parts
              const double v = w * dot(r.value[a], r.value[c]);
              const Eigen::Index i = seam_index(r.rank[a]), j = seam_index(r.rank[c]);
              block.S(i, j) += v;
              block.S(j, i) += v;
            }
          }
          first = end;
        }
      }
      for (std::size_t q = 0; q < b.n; ++q) b.at(q, 0) += mass_diag[L.members[L.start[ln] + q]];
      ok = ok && block.factorise();
    }
    if (!ok) throw std::domain_error("acoustic preconditioner: a line block of the Schur complement is not positive definite");
  }

  // K_c = P^T K P: with (G P)_la = sum over row l's segment in aggregate a,
  // K_c(a, b) = mass(a) delta_ab + theta^2 sum_l (V/rho)_l (G P)_la . (G P)_lb.
  void build_coarse() {
    const Groups& A = aggregates;
    RowSegments& r = aggregate_segments;
    segments(A, r);
    const std::size_t na = A.count();
    // (G P)_la of every segment.
    resize_for_refill(seg_sum, r.seg_row.size());
    const long long ns = (long long)r.seg_row.size();
#pragma omp parallel for schedule(static)
    for (long long q = 0; q < ns; ++q) {
      std::array<double, Dim> s{};
      for (std::size_t e = r.seg_begin[std::size_t(q)]; e < r.seg_end[std::size_t(q)]; ++e)
        for (int k = 0; k < Dim; ++k) s[std::size_t(k)] += r.value[e][std::size_t(k)];
      seg_sum[std::size_t(q)] = s;
    }
    // Row l's segments, in entry order: the segment index of each (for the sum over b).
    row_seg_start.assign(n + 1, 0);
    resize_for_refill(row_seg, r.seg_row.size());
    for (std::size_t q = 0; q < r.seg_row.size(); ++q) ++row_seg_start[r.seg_row[q] + 1];
    for (std::size_t l = 0; l < n; ++l) row_seg_start[l + 1] += row_seg_start[l];
    fill.assign(row_seg_start.begin(), row_seg_start.end() - 1);
    for (std::size_t a = 0; a < na; ++a)
      for (std::size_t q = r.seg_start[a]; q < r.seg_start[a + 1]; ++q) row_seg[fill[r.seg_row[q]]++] = q;
    std::vector<std::vector<std::pair<std::uint32_t, double>>>& row_of = coarse_rows;
    row_of.resize(na);
    const double t2 = theta * theta;
    const long long count = (long long)na;
#pragma omp parallel
    {
      std::vector<double> acc(na, 0.0);
      std::vector<std::uint32_t> touched;
#pragma omp for schedule(dynamic, 8)
      for (long long a = 0; a < count; ++a) {
        touched.clear();
        const auto add = [&](std::uint32_t b, double v) {
          if (acc[b] == 0.0) touched.push_back(b);
          acc[b] += v;
          if (acc[b] == 0.0) acc[b] = std::numeric_limits<double>::min();  // keeps it marked
        };
        double mass = 0;
        for (std::size_t q = A.start[std::size_t(a)]; q < A.start[std::size_t(a) + 1]; ++q) mass += mass_diag[A.members[q]];
        add(std::uint32_t(a), mass);
        for (std::size_t q = r.seg_start[std::size_t(a)]; q < r.seg_start[std::size_t(a) + 1]; ++q) {
          const std::uint32_t l = r.seg_row[q];
          const double w = t2 * vol[l] * inv_rho[l];
          for (std::size_t t = row_seg_start[l]; t < row_seg_start[l + 1]; ++t) {
            const std::size_t qb = row_seg[t];
            add(r.group[r.seg_begin[qb]], w * dot(seg_sum[q], seg_sum[qb]));
          }
        }
        auto& out = row_of[std::size_t(a)];
        out.clear();
        std::sort(touched.begin(), touched.end());
        for (const std::uint32_t b : touched) {
          out.push_back({b, acc[b]});
          acc[b] = 0.0;
        }
      }
    }
    std::vector<Eigen::Triplet<double>>& t = triplets;
    t.clear();
    for (std::size_t a = 0; a < na; ++a)
      for (const auto& [b, v] : row_of[a]) t.emplace_back(int(a), int(b), v);
    const Eigen::Index size = Eigen::Index(na);
    Eigen::SparseMatrix<double> Kc(size, size);
    Kc.setFromTriplets(t.begin(), t.end());
    coarse.compute(Kc);
    if (coarse.info() != Eigen::Success)
      throw std::domain_error("acoustic preconditioner: the coarse Schur complement could not be factorised");
  }

  // (G x)_i = G_ii x_i + sum_j G_ij x_j, per component.
  std::array<double, Dim> gradient_row(std::size_t i, const double* x) const {
    std::array<double, Dim> s{};
    for (int k = 0; k < Dim; ++k) s[std::size_t(k)] = gd[i][std::size_t(k)] * x[i];
    for (std::size_t p = start[i]; p < start[i + 1]; ++p)
      for (int k = 0; k < Dim; ++k) s[std::size_t(k)] += g[p][std::size_t(k)] * x[nbr[p]];
    return s;
  }

  // (G^T (V u))_j / V_j = sum_k G_jj u_k(j) - sum_i G_ji u_k(i): G_ij = -(V_j / V_i) G_ji, so the
  // transpose is read from row j itself. u(k, i) is component k of u at particle i.
  template <class U>
  double transpose_row(std::size_t j, const U& u) const {
    double self = 0, others = 0;
    for (int k = 0; k < Dim; ++k) self += gd[j][std::size_t(k)] * u(k, j);
    for (std::size_t p = start[j]; p < start[j + 1]; ++p)
      for (int k = 0; k < Dim; ++k) others += g[p][std::size_t(k)] * u(k, std::size_t(nbr[p]));
    return self - others;
  }

  // wv = rho^-1 G x (per component, Dim arrays of n), then y = mass_diag x + theta^2 G^T (V wv).
  void apply_schur(const double* x, double* y) {
    double* w = wv.data();
    const long long nn = (long long)n;
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < nn; ++i) {
      const std::array<double, Dim> s = gradient_row(std::size_t(i), x);
      for (int k = 0; k < Dim; ++k) w[std::size_t(k) * n + std::size_t(i)] = inv_rho[std::size_t(i)] * s[std::size_t(k)];
    }
    const double t2 = theta * theta;
    const auto wk = [&](int k, std::size_t i) { return w[std::size_t(k) * n + i]; };
#pragma omp parallel for schedule(static)
    for (long long j = 0; j < nn; ++j)
      y[j] = mass_diag[std::size_t(j)] * x[j] + t2 * vol[std::size_t(j)] * transpose_row(std::size_t(j), wk);
  }

  // y += damping (block of K over each line)^-1 res.
  void smooth(int axis, double* y) {
    const Groups& L = lines[std::size_t(axis)];
    const std::vector<LineBlock>& B = blocks[std::size_t(axis)];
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
std::size_t AcousticSchur<Real, Dim>::coarse_size() const {
  return impl_->aggregates.start.empty() ? 0 : impl_->aggregates.count();
}

template <class Real, int Dim>
void AcousticSchur<Real, Dim>::assemble(const SchurState<Real, Dim>& s, NeighbourPairs<Dim>& pairs,
                                        const SphKernel<Real, Dim>& kernel) {
  const auto started = std::chrono::steady_clock::now();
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
  std::swap(m.start, pairs.start);
  std::swap(m.nbr, pairs.j);
  resize_for_refill(m.g, m.nbr.size());
  m.gd.resize(n);
  const long long nn = (long long)n;
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < nn; ++i) {
    std::array<double, Dim> d{};
    for (std::size_t p = m.start[std::size_t(i)]; p < m.start[std::size_t(i) + 1]; ++p) {
      // The kernel's factor at the pair's separation, as the sweep takes it (in Real).
      double r2 = 0;
      for (int k = 0; k < Dim; ++k) r2 += pairs.r[p][std::size_t(k)] * pairs.r[p][std::size_t(k)];
      const double c = m.vol[m.nbr[p]] * double(kernel.grad_factor(Real(r2)));
      for (int k = 0; k < Dim; ++k) {
        m.g[p][std::size_t(k)] = c * pairs.r[p][std::size_t(k)];
        d[std::size_t(k)] += m.g[p][std::size_t(k)];
      }
    }
    m.gd[std::size_t(i)] = d;
  }
  assembly_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  // Lines along each axis: particles in the same row of spacing-wide bins across it.
  std::array<double, Dim> lo;
  for (int k = 0; k < Dim; ++k) {
    lo[std::size_t(k)] = double(s.x[k][0]);
    for (std::size_t i = 1; i < n; ++i) lo[std::size_t(k)] = std::min(lo[std::size_t(k)], double(s.x[k][i]));
  }
  // Lines: the nearest row of spacing-wide bins (offset 0.5); aggregates: boxes (offset 0).
  const auto bin = [&](int k, std::size_t i, double width, double offset) {
    return (long long)std::floor((double(s.x[k][i]) - lo[std::size_t(k)]) / width + offset);
  };
  std::vector<std::array<long long, Dim>> key(n);
  std::vector<double> along(n);
  for (int axis = 0; axis < Dim; ++axis) {
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < Dim; ++k) key[i][std::size_t(k)] = k == axis ? 0 : bin(k, i, s.spacing, 0.5);
      along[i] = double(s.x[axis][i]);
    }
    m.lines[std::size_t(axis)] = make_groups<Dim>(n, key, along);
  }
  const double width = Impl::aggregate_spacings * s.spacing;
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < Dim; ++k) key[i][std::size_t(k)] = bin(k, i, width, 0.0);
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
  const auto ru = [&](int k, std::size_t i) { return double(r_u[k][i]); };
#pragma omp parallel for schedule(static)
  for (long long j = 0; j < nn; ++j) {
    const std::size_t jj = std::size_t(j);
    b[jj] = m.vol[jj] * m.inv_rho[jj] * double(r_d[jj]) + m.theta * m.vol[jj] * m.transpose_row(jj, ru);
  }
  m.cycle(b.data(), y.data());
  // dd = y / c^2, da = r_u - theta rho^-1 G y
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < nn; ++i) {
    const std::size_t ii = std::size_t(i);
    const std::array<double, Dim> s = m.gradient_row(ii, y.data());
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
