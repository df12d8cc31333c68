#pragma once
// Cell-list neighbour search.
//
// sort() bins the particles into cells of edge >= (radius + skin) / k by a stable counting sort and
// reorders the view's fields into cell order, so a cell is a contiguous index range and a row of
// neighbouring cells along x is one range too: the inner loop reads j contiguously, no gathers.
// Owned particles stay in [0, n_owned) and ghosts in [n_owned, n_total); each is sorted on its
// own, so a cell has one owned and one ghost range. Within a cell particles are ordered by x, so
// every candidate range is sorted by x too and clip() can cut it to the slab that can hold
// neighbours. permutation()[new] = old lets a host map back.
//
// The list stays valid while every particle has moved at most skin/2 from where it was at
// sort(): then all pairs closer than radius are among the candidates. still_valid() checks that.
//
// List skin. The candidate lists below (pair list, cluster list) reach radius + list_skin, where
// list_skin <= skin is the host's to set (set_list_skin; skin unless set): a host that knows its
// particles move less than skin/2 before the next sort (an implicit step's iterates, positions
// held at the step's start) gets lists with fewer candidates outside the support. The lists then
// hold while every particle is within list_skin/2 of its sorted position (lists_valid()); a host
// that finds one beyond it widens them (set_list_skin(skin): rebuilt, no sort). The lists'
// candidates keep their order, so a sum over them is the same bit for bit whatever list_skin is
// (a candidate outside the support adds an exact zero).
//
// Pair list. The sweeps do not walk the cells themselves: pair_list(width) gives, for every owned
// particle i, its candidates as a flat list of items, built once per sort (on first use, for the
// SIMD width asked for) and reused by every sweep until the next sort()/build(). An item is a
// window of `width` consecutive particles [j0, j0 + width) of which lanes [lo, hi) count (width
// 1: a run [j0 + lo, j0 + hi)), with the periodic image shift of its cell range. The candidates
// are the cell ranges clipped to the x slab |x_j - x_i| < radius + skin and trimmed at both ends
// to the first and last particle within Euclidean distance radius + skin, all at the positions of
// the last sort; the windows that hold none within radius + list_skin are dropped and the lanes
// outside those masked off (the windows stay where the whole skin puts them, so a candidate keeps
// its lane). Validity contract: the list holds every pair closer than radius
// while every particle is within list_skin/2 of its position at the last sort, whatever the
// positions are now; it is rebuilt by the next sort()/build() or set_list_skin(), and the
// operators' checked mode (InputCheck::full) verifies the displacement before every sweep.
//
// Cluster list. The SIMD sweep in 2D runs the other way round: a batch holds `width` consecutive
// owned particles (a cluster; clusters never cross a row of cells, so each is compact), and each
// of its candidates j is broadcast to all lanes. cluster_list(width) gives, per cluster, the
// particles within radius + list_skin of one of its members (positions of the last sort), each once,
// in groups of one periodic shift, the same on every SIMD arch (the test is compiled per arch).
// No lane sums are needed: lane l accumulates the sums of particle first + l. Same validity
// contract as the pair list.
//
// Exceptions: the constructor throws std::invalid_argument for bad options. sort() and build()
// throw std::invalid_argument for inconsistent sizes or null pointers, NonFinitePosition (a
// std::invalid_argument) for a NaN or infinite position, naming the particle and the axis, and
// std::invalid_argument for a position outside a periodic box (build() only; sort() wraps). They
// throw std::domain_error for data the grid cannot hold: a particle outside a bounded domain, or
// particles spread so far that the grid would have far more cells than particles. Those two are
// properties of a state (a run that blew up shows them), not of the call, and the driver reports
// them as a diverged run; they stay std::domain_error.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <utility>
#include <vector>

#include "impsph/aligned.hpp"
#include "impsph/particles.hpp"

namespace impsph {

enum class Boundary {
  open,      // bounding box taken from the data at every sort()
  periodic,  // [lo, hi) wraps; positions are wrapped into it by sort()
  bounded,   // [lo, hi] is the domain; a particle outside it is an error
};

template <class Real, int Dim>
struct CellListOptions {
  Real radius = 0;         // interaction radius: the kernel support 2h
  Real skin = 0;           // extra search radius for positions that move after sort()
  // k: cell edge (radius + skin) / k, stencil of 2k + 1 cells per axis. k = 1 measures fastest
  // for the SIMD sweep (longer contiguous runs outweigh the extra candidates; see bench/README.md).
  int cells_per_radius = 1;
  std::array<Boundary, Dim> boundary{};  // open on every axis by default
  std::array<Real, Dim> lo{}, hi{};      // the box of periodic and bounded axes
};

// A NaN or infinite position passed to CellList::sort()/build().
struct NonFinitePosition : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// One item of a particle's candidate list (see "Pair list" above).
struct PairItem {
  std::uint32_t j0;    // first particle of the window (or run)
  std::uint16_t hi;    // candidates are j0 + [lo, hi)
  std::uint8_t lo;
  std::uint8_t shift;  // index into PairList::shifts
};

template <class Real, int Dim>
struct PairList {
  static constexpr int num_shifts = Dim == 2 ? 9 : 27;
  std::size_t width = 0;
  std::vector<std::size_t> start;  // items of owned particle i: [start[i], start[i + 1])
  std::vector<PairItem> items;
  // Periodic image offsets: shift s has wrap (s / 3^d) % 3 - 1 periods on axis d.
  std::array<std::array<Real, Dim>, num_shifts> shifts{};
};

// Candidates [begin, end) of ClusterList::j, all with periodic shift `shift`.
struct ClusterGroup {
  std::uint32_t begin;
  std::uint32_t end;
  std::uint8_t shift;
};

template <class Real, int Dim>
struct ClusterList {
  static constexpr int num_shifts = PairList<Real, Dim>::num_shifts;
  std::size_t width = 0;
  std::vector<std::uint32_t> first;  // cluster c: owned particles [first[c], first[c + 1])
  std::vector<std::uint32_t> group_start;  // its groups: [group_start[c], group_start[c + 1])
  UninitialisedVector<ClusterGroup> groups;
  UninitialisedVector<std::uint32_t> j;  // candidate indices, grouped
  std::array<std::array<Real, Dim>, num_shifts> shifts{};  // as PairList::shifts
  std::size_t num_clusters() const { return first.empty() ? 0 : first.size() - 1; }
};

// A contiguous run of candidate neighbours; shift is the periodic image offset:
// the separation to use is (x_i - shift) - x_j.
template <class Real, int Dim>
struct CellRange {
  std::size_t begin;
  std::size_t end;
  std::array<Real, Dim> shift;
};

template <class Real, int Dim>
class CellList {
 public:
  using Options = CellListOptions<Real, Dim>;
  using Range = CellRange<Real, Dim>;

  explicit CellList(const Options& options);

  // Bins view.x and reorders every non-null field of the view into cell order (periodic axes:
  // positions are wrapped into the box first).
  void sort(ParticleView<Real, Dim>& view);

  // Bins the positions (owned [0, n_owned), ghosts after) without changing them and returns the
  // cell order, permutation()[new] = old. The owner of the fields applies it to every one of
  // them, positions included, before the next sweep. On periodic axes the positions must lie in
  // [lo, hi) (wrap_into_box puts them there).
  const std::vector<std::size_t>& build(const std::array<const Real*, Dim>& x, std::size_t n_owned,
                                        std::size_t n_total);
  // Wraps positions on periodic axes into [lo, hi).
  void wrap_into_box(const std::array<Real*, Dim>& x, std::size_t n) const;

  // Applies the last sort's permutation to another per-particle array of length n_total.
  template <class T>
  void permute(T* field) const {
    std::vector<T> tmp(field, field + n_total_);
    const std::size_t n = n_total_;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) field[i] = tmp[perm_[i]];
  }

  // True while every particle is within skin/2 of its position at the last sort().
  bool still_valid(const std::array<const Real*, Dim>& x) const;
  // The candidate lists' skin ("List skin" above): 0 <= s <= skin, else std::invalid_argument.
  // A new value drops the lists of this sort (rebuilt on next use); not while a sweep runs.
  void set_list_skin(Real s);
  Real list_skin() const { return list_skin_; }
  // True while every particle is within list_skin/2 of its position at the last sort().
  bool lists_valid(const std::array<const Real*, Dim>& x) const;
  // Largest distance of a particle from its position at the last sort().
  Real max_displacement(const std::array<const Real*, Dim>& x) const;
  // The first particle (lowest index) that is farther than limit from its position at the last
  // sort (or whose position is not finite), or n_total() if none is.
  std::size_t first_displaced(const std::array<const Real*, Dim>& x, Real limit) const;

  // The candidate list for SIMD width `width` (1: scalar runs), built on first use after each
  // sort()/build() and kept until the next one (see "Pair list" above). width must be 1 or
  // <= n_total(). Safe to call from several threads at once; the reference stays valid until the
  // next sort()/build().
  const PairList<Real, Dim>& pair_list(std::size_t width) const;

  // The cluster list for SIMD width `width` (see "Cluster list" above), built on first use
  // after each sort()/build(), like pair_list(). 1 <= width <= min(256, n_total()).
  const ClusterList<Real, Dim>& cluster_list(std::size_t width) const;

  // Candidate ranges for the particles of one cell (cleared and refilled).
  void candidate_ranges(std::size_t cell, std::vector<Range>& out) const;

  // Clipping a candidate range to the particles whose x at the last sort lies within
  // radius + skin of particle i's (minus the range's shift): every particle that can be within
  // radius of i now, since both moved less than skin/2. Particles of a cell come in increasing x,
  // so a Clipper walks the bounds forward through the cell instead of searching for them.
  class Clipper {
   public:
    Clipper(const CellList& cells, const Range& r)
        : xr_(cells.x_ref_[0].data()), reach_(cells.opt_.radius + cells.opt_.skin), r_(r), b_(r.begin), e_(r.begin) {}
    // Bounds for particle i; i must not decrease in x between calls.
    std::pair<std::size_t, std::size_t> operator()(std::size_t i) {
      const Real xi = xr_[i] - r_.shift[0];
      while (b_ < r_.end && xr_[b_] < xi - reach_) ++b_;
      if (e_ < b_) e_ = b_;
      while (e_ < r_.end && xr_[e_] <= xi + reach_) ++e_;
      return {b_, e_};
    }

   private:
    const Real* xr_;
    Real reach_;
    Range r_;
    std::size_t b_, e_;
  };

  std::size_t num_cells() const { return num_cells_; }
  std::pair<std::size_t, std::size_t> owned_particles(std::size_t cell) const {
    return {owned_start_[cell], owned_start_[cell + 1]};
  }
  std::pair<std::size_t, std::size_t> ghost_particles(std::size_t cell) const {
    return {n_owned_ + ghost_start_[cell], n_owned_ + ghost_start_[cell + 1]};
  }
  std::size_t cell_of(std::size_t i) const { return cell_of_[i]; }
  const std::vector<std::size_t>& permutation() const { return perm_; }
  std::array<std::size_t, Dim> grid() const { return ncell_; }
  std::array<Real, Dim> cell_edge() const { return edge_; }
  std::size_t n_owned() const { return n_owned_; }
  std::size_t n_total() const { return n_total_; }
  const Options& options() const { return opt_; }
  // Upper bound on candidate ranges per cell (for preallocation).
  std::size_t max_ranges() const;

 private:
  void set_up_grid(const std::array<const Real*, Dim>& x);
  std::size_t cell_index(const std::array<Real, Dim>& pos) const;
  void fill_pair_list(PairList<Real, Dim>& list, std::size_t width) const;
  void fill_cluster_list(ClusterList<Real, Dim>& list, std::size_t width) const;
  void cluster_starts(ClusterList<Real, Dim>& list, std::size_t width) const;
  std::array<std::array<Real, Dim>, PairList<Real, Dim>::num_shifts> shift_table() const;
  std::array<long long, Dim> cell_coords(std::size_t cell) const;
  // segment(first, last, wrap) for every run of cells [first, last) of one row and one periodic
  // image (wrap: periods per axis) in the stencil of the cells cell .. cell + (col_last - cell[0])
  // along x (offsets -k..k on every axis).
  template <class Segment>
  void for_each_stencil_segment(const std::array<long long, Dim>& cell, long long col_last,
                                const Segment& segment) const;

  struct ListCache {
    std::mutex mutex;
    std::vector<std::unique_ptr<PairList<Real, Dim>>> lists;
    std::vector<std::unique_ptr<ClusterList<Real, Dim>>> clusters;
  };

  Options opt_;
  Real list_skin_;
  std::size_t n_owned_ = 0, n_total_ = 0, num_cells_ = 0;
  std::array<std::size_t, Dim> ncell_{};
  std::array<Real, Dim> origin_{}, edge_{}, inv_edge_{}, period_{};
  std::vector<std::size_t> owned_start_, ghost_start_;  // size num_cells + 1
  std::vector<std::uint32_t> cell_of_;
  std::vector<std::size_t> perm_;
  std::array<AlignedVector<Real>, Dim> x_ref_;  // positions at the last sort, in cell order
  // Pair lists of the last sort; replaced (not cleared) by build(), so a copy of the cell list
  // keeps the lists of its own sort.
  mutable std::shared_ptr<ListCache> lists_ = std::make_shared<ListCache>();
};

extern template class CellList<float, 2>;
extern template class CellList<float, 3>;
extern template class CellList<double, 2>;
extern template class CellList<double, 3>;

}  // namespace impsph
