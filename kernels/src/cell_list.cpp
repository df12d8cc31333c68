#include "impsph/cell_list.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace impsph {

namespace {

template <class Real>
std::string str(Real v) {
  std::ostringstream s;
  s.precision(std::numeric_limits<Real>::max_digits10);
  s << v;
  return s.str();
}

long long floor_div(long long a, long long b) {
  long long q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

}  // namespace

template <class Real, int Dim>
CellList<Real, Dim>::CellList(const Options& options) : opt_(options) {
  if (!(opt_.radius > Real(0)) || !std::isfinite(opt_.radius))
    throw std::invalid_argument("CellList: radius must be positive and finite, got " + str(opt_.radius));
  if (!(opt_.skin >= Real(0)) || !std::isfinite(opt_.skin))
    throw std::invalid_argument("CellList: skin must be >= 0 and finite, got " + str(opt_.skin));
  if (opt_.cells_per_radius < 1 || opt_.cells_per_radius > 8)
    throw std::invalid_argument("CellList: cells_per_radius must be in [1, 8], got " +
                                std::to_string(opt_.cells_per_radius));
  const Real search = opt_.radius + opt_.skin;
  for (int d = 0; d < Dim; ++d) {
    if (opt_.boundary[d] == Boundary::open) continue;
    if (!std::isfinite(opt_.lo[d]) || !std::isfinite(opt_.hi[d]) || !(opt_.lo[d] < opt_.hi[d]))
      throw std::invalid_argument("CellList: axis " + std::to_string(d) + " needs a box lo < hi, got [" +
                                  str(opt_.lo[d]) + ", " + str(opt_.hi[d]) + "]");
    if (opt_.boundary[d] == Boundary::periodic && opt_.hi[d] - opt_.lo[d] < Real(2) * search)
      throw std::invalid_argument("CellList: periodic axis " + std::to_string(d) + " has length " +
                                  str(opt_.hi[d] - opt_.lo[d]) +
                                  ", shorter than twice the search radius " + str(search) +
                                  " (a pair would meet more than one image)");
  }
}

template <class Real, int Dim>
void CellList<Real, Dim>::set_up_grid(const std::array<const Real*, Dim>& x) {
  const Real min_edge = (opt_.radius + opt_.skin) / Real(opt_.cells_per_radius);
  double total = 1.0;
  for (int d = 0; d < Dim; ++d) {
    Real lo = opt_.lo[d], hi = opt_.hi[d];
    if (opt_.boundary[d] == Boundary::open) {
      lo = n_total_ ? x[d][0] : Real(0);
      hi = lo;
      for (std::size_t i = 0; i < n_total_; ++i) {
        lo = std::min(lo, x[d][i]);
        hi = std::max(hi, x[d][i]);
      }
    }
    if (opt_.boundary[d] == Boundary::periodic) {
      const Real length = hi - lo;
      const auto n = std::max<std::size_t>(1, std::size_t(std::floor(length / min_edge)));
      ncell_[d] = n;
      edge_[d] = length / Real(n);
      period_[d] = length;
    } else {
      const double cells = std::floor(double(hi - lo) / double(min_edge)) + 1.0;
      if (cells > 1e12)
        throw std::domain_error("CellList: axis " + std::to_string(d) + " spans " + str(hi - lo) +
                                    ", too many cells of edge " + str(min_edge));
      ncell_[d] = std::size_t(cells);
      edge_[d] = min_edge;
      period_[d] = Real(0);
    }
    origin_[d] = lo;
    inv_edge_[d] = Real(1) / edge_[d];
    total *= double(ncell_[d]);
  }
  // A dense grid is only sensible when cells and particles are of the same order.
  const double limit = std::max(16.0 * double(n_total_), double(1 << 20));
  if (total > limit)
    throw std::domain_error("CellList: the particles span " + str(total) + " cells for " +
                                std::to_string(n_total_) +
                                " particles; the domain is too sparse for a cell grid "
                                "(a stray particle far from the others?)");
  num_cells_ = std::size_t(total);
}

template <class Real, int Dim>
std::size_t CellList<Real, Dim>::cell_index(const std::array<Real, Dim>& pos) const {
  std::size_t c = 0;
  for (int d = Dim - 1; d >= 0; --d) {
    const Real s = (pos[d] - origin_[d]) * inv_edge_[d];
    long long k = s > Real(0) ? (long long)(s) : 0;
    if (k >= (long long)ncell_[d]) k = (long long)ncell_[d] - 1;
    c = c * ncell_[d] + std::size_t(k);
  }
  return c;
}

template <class Real, int Dim>
void CellList<Real, Dim>::wrap_into_box(const std::array<Real*, Dim>& x, std::size_t n) const {
  for (int d = 0; d < Dim; ++d) {
    if (opt_.boundary[d] != Boundary::periodic) continue;
    const Real lo = opt_.lo[d], hi = opt_.hi[d];
    for (std::size_t i = 0; i < n; ++i) {
      Real& xi = x[d][i];
      if (std::isfinite(xi) && (xi < lo || xi >= hi)) {
        xi -= (hi - lo) * std::floor((xi - lo) / (hi - lo));
        if (xi >= hi || xi < lo) xi = lo;  // rounding at the seam
      }
    }
  }
}

template <class Real, int Dim>
void CellList<Real, Dim>::sort(ParticleView<Real, Dim>& view) {
  if (view.n_owned > view.n_total)
    throw std::invalid_argument("CellList::sort: n_owned (" + std::to_string(view.n_owned) +
                                ") exceeds n_total (" + std::to_string(view.n_total) + ")");
  std::array<const Real*, Dim> x;
  for (int d = 0; d < Dim; ++d) {
    if (view.n_total && !view.x[d])
      throw std::invalid_argument("CellList::sort: position component " + std::to_string(d) + " is null");
    x[d] = view.x[d];
  }
  if (view.n_total) wrap_into_box(view.x, view.n_total);
  build(x, view.n_owned, view.n_total);
  for (int d = 0; d < Dim; ++d) {
    permute(view.x[d]);
    if (view.u[d]) permute(view.u[d]);
  }
  for (Real* f : {view.rho, view.m, view.vol, view.p})
    if (f) permute(f);
}

template <class Real, int Dim>
const std::vector<std::size_t>& CellList<Real, Dim>::build(const std::array<const Real*, Dim>& x,
                                                           std::size_t n_owned, std::size_t n_total) {
  if (n_owned > n_total)
    throw std::invalid_argument("CellList::build: n_owned (" + std::to_string(n_owned) + ") exceeds n_total (" +
                                std::to_string(n_total) + ")");
  if (n_total >= std::size_t(std::numeric_limits<std::uint32_t>::max()))
    throw std::invalid_argument("CellList::build: too many particles (" + std::to_string(n_total) + ")");
  for (int d = 0; d < Dim; ++d)
    if (n_total && !x[d])
      throw std::invalid_argument("CellList::build: position component " + std::to_string(d) + " is null");
  n_owned_ = n_owned;
  n_total_ = n_total;
  for (int d = 0; d < Dim; ++d) {
    const Real lo = opt_.lo[d], hi = opt_.hi[d];
    for (std::size_t i = 0; i < n_total_; ++i) {
      const Real xi = x[d][i];
      if (!std::isfinite(xi))
        throw std::domain_error("CellList::sort: particle " + std::to_string(i) +
                                " has a non-finite position (axis " + std::to_string(d) + ")");
      if (opt_.boundary[d] == Boundary::periodic && (xi < lo || xi >= hi))
        throw std::invalid_argument("CellList::build: particle " + std::to_string(i) + " at " + str(xi) +
                                    " is outside the periodic box [" + str(lo) + ", " + str(hi) + ") on axis " +
                                    std::to_string(d) + " (wrap_into_box puts it back)");
      if (opt_.boundary[d] == Boundary::bounded && (xi < lo || xi > hi))
        throw std::domain_error("CellList::sort: particle " + std::to_string(i) + " at " + str(xi) +
                                " is outside the bounded domain [" + str(lo) + ", " + str(hi) +
                                "] on axis " + std::to_string(d));
    }
  }
  set_up_grid(x);

  std::vector<std::uint32_t> cell(n_total_);
  const std::size_t n = n_total_;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    std::array<Real, Dim> pos;
    for (int d = 0; d < Dim; ++d) pos[d] = x[d][i];
    cell[i] = std::uint32_t(cell_index(pos));
  }

  // Stable counting sort, owned and ghosts each on their own.
  auto counting_sort = [&](std::size_t first, std::size_t last, std::vector<std::size_t>& start) {
    start.assign(num_cells_ + 1, 0);
    for (std::size_t i = first; i < last; ++i) ++start[cell[i] + 1];
    for (std::size_t c = 0; c < num_cells_; ++c) start[c + 1] += start[c];
    std::vector<std::size_t> next(start.begin(), start.end() - 1);
    for (std::size_t i = first; i < last; ++i) perm_[first + next[cell[i]]++] = i;
  };
  perm_.resize(n_total_);
  counting_sort(0, n_owned_, owned_start_);
  counting_sort(n_owned_, n_total_, ghost_start_);
  // Within a cell, by x (ties by index: deterministic). A row of cells along x is then sorted
  // by x as a whole, which lets the sweep clip each candidate range to |x_j - x_i| < radius+skin.
  const Real* x0 = x[0];
  const auto by_x = [x0](std::size_t a, std::size_t b) { return x0[a] < x0[b] || (x0[a] == x0[b] && a < b); };
  const long long cells = (long long)num_cells_;
#pragma omp parallel for schedule(dynamic, 256)
  for (long long c = 0; c < cells; ++c) {
    std::sort(perm_.begin() + long(owned_start_[c]), perm_.begin() + long(owned_start_[c + 1]), by_x);
    std::sort(perm_.begin() + long(n_owned_ + ghost_start_[c]), perm_.begin() + long(n_owned_ + ghost_start_[c + 1]),
              by_x);
  }

  cell_of_.resize(n_total_);
  for (std::size_t i = 0; i < n_total_; ++i) cell_of_[i] = cell[perm_[i]];
  for (int d = 0; d < Dim; ++d) {
    x_ref_[d].resize(n_total_);
    for (std::size_t i = 0; i < n_total_; ++i) x_ref_[d][i] = x[d][perm_[i]];
  }
  return perm_;
}

template <class Real, int Dim>
Real CellList<Real, Dim>::max_displacement(const std::array<const Real*, Dim>& x) const {
  Real max2 = 0;
  const std::size_t n = n_total_;
#pragma omp parallel for schedule(static) reduction(max : max2)
  for (std::size_t i = 0; i < n; ++i) {
    Real r2 = 0;
    for (int d = 0; d < Dim; ++d) {
      const Real dx = x[d][i] - x_ref_[d][i];
      r2 += dx * dx;
    }
    // A NaN position must never pass as valid.
    if (!(r2 <= max2)) max2 = std::isnan(r2) ? std::numeric_limits<Real>::infinity() : r2;
  }
  return std::sqrt(max2);
}

template <class Real, int Dim>
bool CellList<Real, Dim>::still_valid(const std::array<const Real*, Dim>& x) const {
  return max_displacement(x) <= Real(0.5) * opt_.skin;
}

template <class Real, int Dim>
std::size_t CellList<Real, Dim>::max_ranges() const {
  const std::size_t w = 2 * std::size_t(opt_.cells_per_radius) + 1;
  std::size_t rows = 1;
  for (int d = 1; d < Dim; ++d) rows *= w;
  return rows * w * 2;
}

template <class Real, int Dim>
void CellList<Real, Dim>::candidate_ranges(std::size_t cell, std::vector<Range>& out) const {
  out.clear();
  const long long k = opt_.cells_per_radius;
  std::array<long long, Dim> c;
  {
    std::size_t rest = cell;
    for (int d = 0; d < Dim; ++d) {
      c[d] = (long long)(rest % ncell_[d]);
      rest /= ncell_[d];
    }
  }
  // Walk the rows of the stencil (all offsets on axes 1..Dim-1), then merge runs along x.
  std::array<long long, Dim> off;
  off.fill(-k);
  for (;;) {
    std::size_t row = 0;
    std::array<Real, Dim> shift{};
    bool inside = true;
    for (int d = Dim - 1; d >= 1; --d) {
      long long cd = c[d] + off[d];
      const long long nd = (long long)ncell_[d];
      if (opt_.boundary[d] == Boundary::periodic) {
        const long long wrap = floor_div(cd, nd);
        cd -= wrap * nd;
        shift[d] = Real(wrap) * period_[d];
      } else if (cd < 0 || cd >= nd) {
        inside = false;
        break;
      }
      row = row * ncell_[d] + std::size_t(cd);
    }
    if (inside) {
      const std::size_t base = row * ncell_[0];
      const long long n0 = (long long)ncell_[0];
      long long seg_first = -1, seg_last = -1;
      Real seg_shift = 0;
      auto flush = [&]() {
        if (seg_first < 0) return;
        Range r;
        r.shift = shift;
        r.shift[0] = seg_shift;
        r.begin = owned_start_[base + seg_first];
        r.end = owned_start_[base + seg_last + 1];
        if (r.end > r.begin) out.push_back(r);
        r.begin = n_owned_ + ghost_start_[base + seg_first];
        r.end = n_owned_ + ghost_start_[base + seg_last + 1];
        if (r.end > r.begin) out.push_back(r);
      };
      for (long long o = -k; o <= k; ++o) {
        long long c0 = c[0] + o;
        Real s0 = 0;
        if (opt_.boundary[0] == Boundary::periodic) {
          const long long wrap = floor_div(c0, n0);
          c0 -= wrap * n0;
          s0 = Real(wrap) * period_[0];
        } else if (c0 < 0 || c0 >= n0) {
          continue;
        }
        if (seg_first >= 0 && c0 == seg_last + 1 && s0 == seg_shift) {
          seg_last = c0;
        } else {
          flush();
          seg_first = seg_last = c0;
          seg_shift = s0;
        }
      }
      flush();
    }
    int d = 1;
    for (; d < Dim; ++d) {
      if (++off[d] <= k) break;
      off[d] = -k;
    }
    if (d == Dim) break;
  }
}

template class CellList<float, 2>;
template class CellList<float, 3>;
template class CellList<double, 2>;
template class CellList<double, 3>;

}  // namespace impsph
