#include "impsph/cell_list.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <omp.h>

#include "cluster_scan.hpp"
#include "impsph/static_schedule.hpp"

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
CellList<Real, Dim>::CellList(const Options& options) : opt_(options), list_skin_(options.skin) {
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
  lists_ = std::make_shared<ListCache>();  // the pair lists of the previous sort are gone
  n_owned_ = 0;
  n_total_ = 0;
  for (int d = 0; d < Dim; ++d) {
    const Real lo = opt_.lo[d], hi = opt_.hi[d];
    for (std::size_t i = 0; i < n_total; ++i) {
      const Real xi = x[d][i];
      if (!std::isfinite(xi))
        throw NonFinitePosition("CellList::build: particle " + std::to_string(i) + " has a non-finite position (" +
                                str(xi) + " on axis " + std::to_string(d) + ")");
      if (opt_.boundary[d] == Boundary::periodic && (xi < lo || xi >= hi))
        throw std::invalid_argument("CellList::build: particle " + std::to_string(i) + " at " + str(xi) +
                                    " is outside the periodic box [" + str(lo) + ", " + str(hi) + ") on axis " +
                                    std::to_string(d) + " (wrap_into_box puts it back)");
      if (opt_.boundary[d] == Boundary::bounded && (xi < lo || xi > hi))
        throw std::domain_error("CellList::build: particle " + std::to_string(i) + " at " + str(xi) +
                                " is outside the bounded domain [" + str(lo) + ", " + str(hi) +
                                "] on axis " + std::to_string(d));
    }
  }
  n_owned_ = n_owned;
  n_total_ = n_total;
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
std::size_t CellList<Real, Dim>::first_displaced(const std::array<const Real*, Dim>& x, Real limit) const {
  const std::size_t n = n_total_;
  long long first = (long long)n;
  const Real limit2 = limit * limit;
  const auto r2_at = [&](std::size_t i) {
    Real r2 = 0;
    for (int d = 0; d < Dim; ++d) {
      const Real dx = x[d][i] - x_ref_[d][i];
      r2 += dx * dx;
    }
    return r2;
  };
  // Block by block without branches (the loop vectorises); a block with a displaced particle is
  // searched again for the first one.
  constexpr std::size_t block = 1024;
  const long long nblocks = (long long)((n + block - 1) / block);
#pragma omp parallel for schedule(static) reduction(min : first)
  for (long long b = 0; b < nblocks; ++b) {
    const std::size_t i0 = std::size_t(b) * block, i1 = std::min(n, i0 + block);
    int far = 0;
    for (std::size_t i = i0; i < i1; ++i) far |= int(!(r2_at(i) <= limit2));  // NaN counts as displaced
    if (!far) continue;
    for (std::size_t i = i0; i < i1; ++i)
      if (!(r2_at(i) <= limit2)) {
        first = std::min(first, (long long)i);
        break;
      }
  }
  return std::size_t(first);
}

template <class Real, int Dim>
const PairList<Real, Dim>& CellList<Real, Dim>::pair_list(std::size_t width) const {
  if (width < 1 || width > 256 || (width > 1 && width > n_total_))
    throw std::invalid_argument("CellList::pair_list: width " + std::to_string(width) + " for " +
                                std::to_string(n_total_) + " particles");
  const std::shared_ptr<ListCache> cache = lists_;
  std::lock_guard<std::mutex> lock(cache->mutex);
  for (const auto& l : cache->lists)
    if (l->width == width) return *l;
  auto list = std::make_unique<PairList<Real, Dim>>();
  fill_pair_list(*list, width);
  cache->lists.push_back(std::move(list));
  return *cache->lists.back();
}

template <class Real, int Dim>
std::array<std::array<Real, Dim>, PairList<Real, Dim>::num_shifts> CellList<Real, Dim>::shift_table() const {
  std::array<std::array<Real, Dim>, PairList<Real, Dim>::num_shifts> t{};
  for (int s = 0; s < PairList<Real, Dim>::num_shifts; ++s) {
    int rest = s;
    for (int d = 0; d < Dim; ++d) {
      t[s][d] = Real(rest % 3 - 1) * period_[d];
      rest /= 3;
    }
  }
  return t;
}

template <class Real, int Dim>
const ClusterList<Real, Dim>& CellList<Real, Dim>::cluster_list(std::size_t width) const {
  if (width < 1 || width > 256 || width > n_total_)
    throw std::invalid_argument("CellList::cluster_list: width " + std::to_string(width) + " for " +
                                std::to_string(n_total_) + " particles");
  const std::shared_ptr<ListCache> cache = lists_;
  std::lock_guard<std::mutex> lock(cache->mutex);
  for (const auto& l : cache->clusters)
    if (l->width == width) return *l;
  auto list = std::make_unique<ClusterList<Real, Dim>>();
  fill_cluster_list(*list, width);
  cache->clusters.push_back(std::move(list));
  return *cache->clusters.back();
}

// Clusters: up to `width` consecutive owned particles of one row of cells (cell_of_ does not
// decrease along the owned range, and a row is the cells of one index on the axes above x).
template <class Real, int Dim>
void CellList<Real, Dim>::cluster_starts(ClusterList<Real, Dim>& list, std::size_t width) const {
  const std::size_t row_len = ncell_[0];
  list.first.clear();
  for (std::size_t i = 0; i < n_owned_;) {
    list.first.push_back(std::uint32_t(i));
    const std::size_t row = cell_of_[i] / row_len;
    std::size_t e = i + 1;
    while (e < n_owned_ && e - i < width && cell_of_[e] / row_len == row) ++e;
    i = e;
  }
  list.first.push_back(std::uint32_t(n_owned_));
}

namespace {

// Where a cluster's candidates and groups went: the thread that scanned it and its ranges in
// that thread's arrays.
struct ClusterOutput {
  std::size_t thread = 0, j0 = 0, nj = 0, g0 = 0, ng = 0;
};

// One thread's work on the clusters it takes: the candidates within reach of each (cluster_scan
// over the segments of its stencil), grouped by periodic shift. The candidate and group arrays
// are the thread's own from build to build (thread_local: a run builds a list at every sort, and
// fresh ones would be fresh pages every time, faulted in one by one).
template <class Real, int Dim>
struct ClusterScanner {
  // One segment of the stencil: its shift and its candidates js[begin, end).
  struct Segment {
    std::uint8_t shift;
    std::size_t begin, end;
  };

  UninitialisedVector<std::uint32_t>& js;
  UninitialisedVector<ClusterGroup>& gs;
  std::vector<Segment> segments;
  std::vector<std::uint32_t> in_box, reordered;
  std::vector<double> box_r2;
  // The cluster's positions in double, axis by axis (width <= 256), padded with infinities
  // (never within reach) for the batches of cluster_scan.
  std::array<std::array<double, 256 + cluster_scan::padding>, Dim> xc;
  const cluster_scan::Passes<Real, Dim>& pass = cluster_scan::passes<Real, Dim>();
  cluster_scan::Cluster<Dim> cluster;
  std::array<const Real*, Dim> xr;
  std::size_t j_begin = 0;

  ClusterScanner(UninitialisedVector<std::uint32_t>& j, UninitialisedVector<ClusterGroup>& g, double reach2,
                 const std::array<const Real*, Dim>& x)
      : js(j), gs(g), xr(x) {
    js.clear();
    gs.clear();
    cluster.reach2 = reach2;
    for (int d = 0; d < Dim; ++d) cluster.x[d] = xc[d].data();
  }

  // Particles [a, a + len): their positions and bounding box; a fresh candidate list.
  void load(std::size_t a, std::size_t len) {
    cluster.len = len;
    for (int d = 0; d < Dim; ++d) {
      for (std::size_t i = 0; i < len; ++i) xc[d][i] = double(xr[d][a + i]);
      for (std::size_t i = len; i < len + cluster_scan::padding; ++i) xc[d][i] = std::numeric_limits<double>::infinity();
      double& lo = cluster.lo[d];
      double& hi = cluster.hi[d];
      lo = hi = xc[d][0];
      for (std::size_t i = 0; i < len; ++i) {
        lo = std::min(lo, xc[d][i]);
        hi = std::max(hi, xc[d][i]);
      }
    }
    j_begin = js.size();
    segments.clear();
  }

  // The candidates [jb, je) within reach under shift s (segment id).
  void scan(std::size_t jb, std::size_t je, const std::array<double, Dim>& s, std::uint8_t id) {
    const std::size_t n = je - jb, before = js.size();
    if (in_box.size() < n) {
      in_box.resize(n);
      box_r2.resize(n);
    }
    js.resize(before + n);
    const std::size_t kept = pass.scan(cluster, xr, jb, je, s, box_r2.data(), in_box.data(), js.data() + before);
    js.resize(before + kept);
    if (kept > 0) segments.push_back(Segment{id, before, js.size()});
  }

  // One group per shift (almost always one, then already in order), each in visiting order.
  ClusterOutput finish(std::size_t thread) {
    const bool one_shift =
        std::all_of(segments.begin(), segments.end(), [&](const Segment& g) { return g.shift == segments[0].shift; });
    if (!one_shift) {
      std::stable_sort(segments.begin(), segments.end(), [](const Segment& g, const Segment& h) { return g.shift < h.shift; });
      reordered.clear();
      for (Segment& g : segments) {
        const std::size_t begin = j_begin + reordered.size();
        reordered.insert(reordered.end(), js.begin() + long(g.begin), js.begin() + long(g.end));
        g.end = begin + (g.end - g.begin);
        g.begin = begin;
      }
      std::copy(reordered.begin(), reordered.end(), js.begin() + long(j_begin));
    }
    const std::size_t g_begin = gs.size();
    for (std::size_t q = 0; q < segments.size(); ++q) {
      const Segment& g = segments[q];
      const auto lo_j = std::uint32_t(g.begin - j_begin), hi_j = std::uint32_t(g.end - j_begin);
      if (q > 0 && g.shift == segments[q - 1].shift)
        gs.back().end = hi_j;
      else
        gs.push_back(ClusterGroup{lo_j, hi_j, g.shift});
    }
    return ClusterOutput{thread, j_begin, js.size() - j_begin, g_begin, gs.size() - g_begin};
  }
};

// The threads' candidates and groups copied into the list, cluster by cluster. Each thread copies
// the clusters the sweep will give it (traverse_clusters): their part of the list is then in its
// caches.
template <class Real, int Dim>
void gather_clusters(ClusterList<Real, Dim>& list, std::size_t n_owned, const std::vector<ClusterOutput>& where,
                     const std::vector<const std::uint32_t*>& js_of, const std::vector<const ClusterGroup*>& gs_of) {
  const std::size_t nclusters = list.num_clusters();
  list.group_start.assign(nclusters + 1, 0);
  std::vector<std::size_t> j_start(nclusters + 1, 0);
  for (std::size_t c = 0; c < nclusters; ++c) {
    list.group_start[c + 1] = list.group_start[c] + std::uint32_t(where[c].ng);
    j_start[c + 1] = j_start[c] + where[c].nj;
  }
  if (j_start[nclusters] >= std::size_t(std::numeric_limits<std::uint32_t>::max()))
    throw std::invalid_argument("CellList::cluster_list: too many candidates (" + std::to_string(j_start[nclusters]) + ")");
  list.groups.resize(list.group_start[nclusters]);
  list.j.resize(j_start[nclusters]);
#pragma omp parallel
  {
    const auto [c_begin, c_end] = static_items(list.first.data(), nclusters, n_owned);
    for (std::size_t c = c_begin; c < c_end; ++c) {
      const ClusterOutput& w = where[c];
      const std::uint32_t* js = js_of[w.thread] + w.j0;
      std::copy(js, js + w.nj, list.j.begin() + long(j_start[c]));
      const ClusterGroup* gs = gs_of[w.thread] + w.g0;
      for (std::size_t g = 0; g < w.ng; ++g) {
        ClusterGroup q = gs[g];
        q.begin += std::uint32_t(j_start[c]);
        q.end += std::uint32_t(j_start[c]);
        list.groups[list.group_start[c] + g] = q;
      }
    }
  }
}

}  // namespace

template <class Real, int Dim>
void CellList<Real, Dim>::fill_cluster_list(ClusterList<Real, Dim>& list, std::size_t width) const {
  list.width = width;
  list.shifts = shift_table();
  cluster_starts(list, width);
  const std::size_t nclusters = list.num_clusters(), row_len = ncell_[0];
  // As in fill_pair_list: radius + list_skin, widened by a few ulps.
  const double reach = (double(opt_.radius) + double(list_skin_)) * (1.0 + 64.0 * std::numeric_limits<Real>::epsilon());
  std::vector<ClusterOutput> where(nclusters);
  const std::size_t max_threads = std::size_t(omp_get_max_threads());
  std::vector<const std::uint32_t*> js_of(max_threads, nullptr);
  std::vector<const ClusterGroup*> gs_of(max_threads, nullptr);
  std::array<const Real*, Dim> xr;
  for (int d = 0; d < Dim; ++d) xr[d] = x_ref_[d].data();
#pragma omp parallel
  {
    const std::size_t t = std::size_t(omp_get_thread_num());
    static thread_local UninitialisedVector<std::uint32_t> js;
    static thread_local UninitialisedVector<ClusterGroup> gs;
    ClusterScanner<Real, Dim> scanner(js, gs, reach * reach, xr);
#pragma omp for schedule(dynamic, 16)
    for (long long cc = 0; cc < (long long)nclusters; ++cc) {
      const std::size_t c = std::size_t(cc), a = list.first[c], b = list.first[c + 1];
      scanner.load(a, b - a);
      // The stencil of the cluster's cells: one row, columns from those of its first and last.
      const long long col_last = (long long)(cell_of_[b - 1] % row_len);
      for_each_stencil_segment(cell_coords(cell_of_[a]), col_last,
                               [&](std::size_t first, std::size_t last, const std::array<long long, Dim>& wrap) {
                                 std::array<double, Dim> s;
                                 int id = 0, scale = 1;
                                 for (int d = 0; d < Dim; ++d, scale *= 3) {
                                   s[d] = double(Real(wrap[d]) * period_[d]);
                                   id += int(wrap[d] + 1) * scale;
                                 }
                                 scanner.scan(owned_start_[first], owned_start_[last], s, std::uint8_t(id));
                                 scanner.scan(n_owned_ + ghost_start_[first], n_owned_ + ghost_start_[last], s,
                                              std::uint8_t(id));
                               });
      where[c] = scanner.finish(t);
    }
    js_of[t] = js.data();
    gs_of[t] = gs.data();
  }
  gather_clusters(list, n_owned_, where, js_of, gs_of);
}

template <class Real, int Dim>
void CellList<Real, Dim>::fill_pair_list(PairList<Real, Dim>& list, std::size_t width) const {
  list.width = width;
  list.shifts = shift_table();
  const auto shift_id = [this](const Range& r) {
    int id = 0, scale = 1;
    for (int d = 0; d < Dim; ++d) {
      const int wrap = period_[d] > Real(0) ? int(std::lround(double(r.shift[d]) / double(period_[d]))) : 0;
      id += (wrap + 1) * scale;
      scale *= 3;
    }
    return std::uint8_t(id);
  };
  // Trimming radii: radius + skin (where the windows start) and radius + list_skin (which
  // windows and lanes are kept), widened by a few ulps so that rounding in this test and in the
  // sweep's never drops a pair the cell ranges hold.
  const double widen = 1.0 + 64.0 * std::numeric_limits<Real>::epsilon();
  const double reach = (double(opt_.radius) + double(opt_.skin)) * widen;
  const double reach2 = reach * reach;
  const double tight = (double(opt_.radius) + double(list_skin_)) * widen;
  const double tight2 = tight * tight;
  const std::size_t W = width, n_total = n_total_;
  std::vector<std::vector<PairItem>> per_cell(num_cells_);
  list.start.assign(n_owned_ + 1, 0);
  const long long ncells = (long long)num_cells_;
#pragma omp parallel
  {
    std::vector<Range> ranges;
    ranges.reserve(max_ranges());
    std::vector<Clipper> clippers;
    clippers.reserve(max_ranges());
#pragma omp for schedule(dynamic, 16)
    for (long long c = 0; c < ncells; ++c) {
      const std::size_t ib = owned_start_[std::size_t(c)], ie = owned_start_[std::size_t(c) + 1];
      if (ib == ie) continue;
      candidate_ranges(std::size_t(c), ranges);
      clippers.clear();
      for (const auto& r : ranges) clippers.emplace_back(*this, r);
      auto& out = per_cell[std::size_t(c)];
      for (std::size_t i = ib; i < ie; ++i) {
        const std::size_t before = out.size();
        for (std::size_t k = 0; k < ranges.size(); ++k) {
          const Range& r = ranges[k];
          auto [jb, je] = clippers[k](i);
          std::array<double, Dim> xi;
          for (int d = 0; d < Dim; ++d) xi[d] = double(x_ref_[d][i]) - double(r.shift[d]);
          const auto far = [&](std::size_t j, double limit2) {
            double s = 0;
            for (int d = 0; d < Dim; ++d) {
              const double t = xi[d] - double(x_ref_[d][j]);
              s += t * t;
            }
            return !(s < limit2);
          };
          while (jb < je && far(jb, reach2)) ++jb;
          while (je > jb && far(je - 1, reach2)) --je;
          std::size_t tb = jb, te = je;
          if (tight2 < reach2) {
            while (tb < te && far(tb, tight2)) ++tb;
            while (te > tb && far(te - 1, tight2)) --te;
          }
          const std::uint8_t sid = shift_id(r);
          if (W == 1) {
            for (std::size_t j = tb; j < te; j += 65535)
              out.push_back(PairItem{std::uint32_t(j), std::uint16_t(std::min<std::size_t>(65535, te - j)), 0, sid});
            continue;
          }
          for (std::size_t j = jb; j < je; j += W) {
            const std::size_t lo = std::max(j, tb), hi = std::min(te, j + W);
            if (lo >= hi) continue;
            // A window must lie inside [0, n_total): the last one of the array is moved back
            // and its leading lanes (done by the window before, or outside the run) masked off.
            const std::size_t j0 = j + W <= n_total ? j : n_total - W;
            out.push_back(PairItem{std::uint32_t(j0), std::uint16_t(hi - j0), std::uint8_t(lo - j0), sid});
          }
        }
        list.start[i + 1] = out.size() - before;
      }
    }
  }
  for (std::size_t i = 0; i < n_owned_; ++i) list.start[i + 1] += list.start[i];
  list.items.resize(list.start[n_owned_]);
#pragma omp parallel for schedule(dynamic, 64)
  for (long long c = 0; c < ncells; ++c) {
    const auto& v = per_cell[std::size_t(c)];
    if (!v.empty()) std::copy(v.begin(), v.end(), list.items.begin() + long(list.start[owned_start_[std::size_t(c)]]));
  }
}

template <class Real, int Dim>
bool CellList<Real, Dim>::still_valid(const std::array<const Real*, Dim>& x) const {
  return max_displacement(x) <= Real(0.5) * opt_.skin;
}

template <class Real, int Dim>
void CellList<Real, Dim>::set_list_skin(Real s) {
  if (!(s >= Real(0) && s <= opt_.skin))
    throw std::invalid_argument("CellList::set_list_skin: the list skin must be in [0, skin = " + str(opt_.skin) +
                                "], got " + str(s));
  if (s == list_skin_) return;
  list_skin_ = s;
  lists_ = std::make_shared<ListCache>();  // the lists of the old reach are gone
}

template <class Real, int Dim>
bool CellList<Real, Dim>::lists_valid(const std::array<const Real*, Dim>& x) const {
  return max_displacement(x) <= Real(0.5) * list_skin_;
}

template <class Real, int Dim>
std::size_t CellList<Real, Dim>::max_ranges() const {
  const std::size_t w = 2 * std::size_t(opt_.cells_per_radius) + 1;
  std::size_t rows = 1;
  for (int d = 1; d < Dim; ++d) rows *= w;
  return rows * w * 2;
}

template <class Real, int Dim>
template <class Segment>
void CellList<Real, Dim>::for_each_stencil_segment(const std::array<long long, Dim>& cell, long long col_last,
                                                   const Segment& segment) const {
  const long long k = opt_.cells_per_radius;
  const long long n0 = (long long)ncell_[0];
  // Walk the rows of the stencil (all offsets on axes 1..Dim-1), then merge runs along x.
  std::array<long long, Dim> off;
  off.fill(-k);
  for (;;) {
    std::size_t row = 0;
    std::array<long long, Dim> wrap{};
    bool inside = true;
    for (int d = Dim - 1; d >= 1; --d) {
      long long cd = cell[d] + off[d];
      const long long nd = (long long)ncell_[d];
      if (opt_.boundary[d] == Boundary::periodic) {
        wrap[d] = floor_div(cd, nd);
        cd -= wrap[d] * nd;
      } else if (cd < 0 || cd >= nd) {
        inside = false;
        break;
      }
      row = row * ncell_[d] + std::size_t(cd);
    }
    if (inside) {
      const std::size_t base = row * ncell_[0];
      long long seg_first = -1, seg_last = -1;
      auto flush = [&]() {
        if (seg_first >= 0) segment(base + std::size_t(seg_first), base + std::size_t(seg_last) + 1, wrap);
      };
      for (long long o = cell[0] - k; o <= col_last + k; ++o) {
        long long c0 = o, w0 = 0;
        if (opt_.boundary[0] == Boundary::periodic) {
          w0 = floor_div(c0, n0);
          c0 -= w0 * n0;
        } else if (c0 < 0 || c0 >= n0) {
          continue;
        }
        if (seg_first >= 0 && c0 == seg_last + 1 && w0 == wrap[0]) {
          seg_last = c0;
        } else {
          flush();
          seg_first = seg_last = c0;
          wrap[0] = w0;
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

template <class Real, int Dim>
std::array<long long, Dim> CellList<Real, Dim>::cell_coords(std::size_t cell) const {
  std::array<long long, Dim> c;
  for (int d = 0; d < Dim; ++d) {
    c[d] = (long long)(cell % ncell_[d]);
    cell /= ncell_[d];
  }
  return c;
}

template <class Real, int Dim>
void CellList<Real, Dim>::candidate_ranges(std::size_t cell, std::vector<Range>& out) const {
  out.clear();
  const auto c = cell_coords(cell);
  for_each_stencil_segment(c, c[0], [&](std::size_t first, std::size_t last, const std::array<long long, Dim>& wrap) {
    Range r;
    for (int d = 0; d < Dim; ++d) r.shift[d] = Real(wrap[d]) * period_[d];
    r.begin = owned_start_[first];
    r.end = owned_start_[last];
    if (r.end > r.begin) out.push_back(r);
    r.begin = n_owned_ + ghost_start_[first];
    r.end = n_owned_ + ghost_start_[last];
    if (r.end > r.begin) out.push_back(r);
  });
}

template class CellList<float, 2>;
template class CellList<float, 3>;
template class CellList<double, 2>;
template class CellList<double, 3>;

}  // namespace impsph
