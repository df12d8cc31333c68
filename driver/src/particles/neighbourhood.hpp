#pragma once
// The cell list's life cycle during a run, and the operator sweep.
//
// prepare() is called before every rate sweep with the positions the sweep will use (a field of
// the particles: the state's, or a mid-point or stage copy). At the first sweep of a step it
// always sorts (so a run restarted at a step boundary repeats the same sorts and stays
// bit-identical); later only when a particle moved more than skin/2 since the last sort (or
// always, for testing). A sort hands its cell order to the particles, which apply it to every
// field at once.
//
// Lists. The sweeps walk candidate lists (impsph/cell_list.hpp, "List skin") that reach only as
// far as the motion between two sorts needs, so that fewer candidates lie outside the support.
// At a step's first sort the list skin is four times the largest displacement from the sorted
// positions seen between the sort before and this one (a pair's two particles may each move
// twice as far as last time), at least skin/32 and at most the skin; the first sort of a run, a sort within a step and
// --lists full take the whole skin. A particle that moves beyond list_skin/2 widens the lists to
// the skin (a rebuild of the lists, no sort, counted by list_widenings()). Lists keep their
// candidates' order, so results do not depend on any of this.
//
// Guard: particles that clump into a few cells make a sweep O(N^2). After every sort the
// largest cell is compared with the largest of the first sort; more than clump_factor times
// as many particles (and clump_margin more) stops the step with std::domain_error (the run
// loop reports it as a divergence, exit 3), naming the cell.
//
// Periodic axes: the sweep's image shifts assume the frame of the last sort, so positions must
// stay continuous between sorts and are wrapped only at a sort, and consistently: the whole
// periods that bring xs into the box are subtracted from every position field of that particle
// (the state's x and every field registered as positions), not from xs alone. Every step starts
// with a sort, so the state is wrapped once a step and is at most a step's motion out of the box.
//
// Distributed (the particles have a Distribution): whether to sort is decided by all ranks
// together (any rank's particle beyond skin/2 sorts everywhere); a sort wraps the owned particles,
// migrates them at the first sort of a step, rebuilds the halo (particles/distribution.hpp) and
// sorts owned particles and ghosts, each among themselves, in one cell list. Every sweep first
// refreshes the ghost values of the fields it reads. Errors of the cell list on any rank are
// raised on all (parallel/collective.hpp).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "impsph/cell_list.hpp"
#include "impsph/operators.hpp"
#include "parallel/collective.hpp"
#include "particles/distribution.hpp"
#include "particles/settings.hpp"
#include "particles/particles.hpp"

namespace impsph {

// Particle i's neighbours are j[start[i], start[i + 1]), with separations r = (x_i - shift) - x_j.
template <int Dim>
struct NeighbourPairs {
  std::vector<std::size_t> start;
  std::vector<std::uint32_t> j;
  std::vector<std::array<double, Dim>> r;
};

// Every pair of the n owned particles closer than radius at positions x, from the candidates of
// a cell list that has sorted them (each within skin/2 of where it was sorted): for operators
// that are assembled rather than swept (the implicit step's preconditioner). Each particle's list
// is in candidate order, whatever the thread count.
// A buffer about to be overwritten whole: resized without copying what it held, and with room to
// grow (a pair list's length changes a little from one step to the next).
template <class V>
void resize_for_refill(V& v, std::size_t n) {
  if (n > v.capacity()) {
    V fresh;
    fresh.reserve(n + n / 8);
    v.swap(fresh);
  }
  v.resize(n);
}

// Into out, whose buffers are reused.
template <class Real, int Dim>
void neighbour_pairs(const CellList<Real, Dim>& cells, const std::array<const Real*, Dim>& x, std::size_t n,
                     double radius, NeighbourPairs<Dim>& out) {
  if (n >= std::size_t(UINT32_MAX)) throw std::length_error("too many particles for a pair list");
  out.start.assign(n + 1, 0);
  const double r2max = radius * radius;
  const long long ncells = (long long)cells.num_cells();
  // Twice over the same candidates: count, then fill at the counted offsets.
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      for (std::size_t i = 0; i < n; ++i) out.start[i + 1] += out.start[i];
      resize_for_refill(out.j, out.start[n]);
      resize_for_refill(out.r, out.start[n]);
    }
#pragma omp parallel
    {
      std::vector<CellRange<Real, Dim>> ranges;
#pragma omp for schedule(dynamic, 16)
      for (long long c = 0; c < ncells; ++c) {
        const auto [b, e] = cells.owned_particles(std::size_t(c));
        if (b == e) continue;
        cells.candidate_ranges(std::size_t(c), ranges);
        for (std::size_t i = b; i < e; ++i) {
          std::size_t at = pass == 1 ? out.start[i] : 0, count = 0;
          for (const auto& rg : ranges)
            for (std::size_t j = rg.begin; j < rg.end && j < n; ++j) {
              if (j == i) continue;
              std::array<double, Dim> d;
              double r2 = 0;
              for (int k = 0; k < Dim; ++k) {
                d[k] = double(x[k][i]) - double(rg.shift[k]) - double(x[k][j]);
                r2 += d[k] * d[k];
              }
              if (!(r2 < r2max)) continue;
              if (pass == 1) {
                out.j[at] = std::uint32_t(j);
                out.r[at++] = d;
              } else {
                ++count;
              }
            }
          if (pass == 0) out.start[i + 1] = count;
        }
      }
    }
  }
}

template <class Real, int Dim>
NeighbourPairs<Dim> neighbour_pairs(const CellList<Real, Dim>& cells, const std::array<const Real*, Dim>& x,
                                    std::size_t n, double radius) {
  NeighbourPairs<Dim> out;
  neighbour_pairs<Real, Dim>(cells, x, n, radius, out);
  return out;
}

template <class Real, int Dim>
class Neighbourhood {
 public:
  // radius: the kernel's support; h: the unit of the skin.
  // Throws std::invalid_argument for a periodic box too small for the search (a pair would meet
  // more than one image).
  Neighbourhood(Real radius, double h, const NeighbourSettings& s) : rebuild_(s.rebuild), lists_(s.lists) {
    options_.radius = radius;
    options_.skin = Real(s.skin * h);
    options_.cells_per_radius = s.cells_per_radius;
    for (int d = 0; d < Dim; ++d) {
      options_.boundary[d] = s.domain.boundary[std::size_t(d)];
      options_.lo[d] = Real(s.domain.lo[std::size_t(d)]);
      options_.hi[d] = Real(s.domain.hi[std::size_t(d)]);
      const double length = s.domain.hi[std::size_t(d)] - s.domain.lo[std::size_t(d)];
      const double search = double(radius) + s.skin * h;
      if (s.domain.periodic(d) && !(length >= 2 * search))
        throw std::invalid_argument(fmt::format(
            "the periodic box ({:g} along axis {}) is shorter than twice the kernel support plus the skin "
            "({:g}): use a larger --nx, or a smaller --hdx or --skin",
            length, d, 2 * search));
    }
    cells_ = std::make_unique<CellList<Real, Dim>>(options_);
  }

  void start_step() { step_started_ = true; }

  // Makes the cell list valid for the positions xs; returns true if it sorted.
  bool prepare(Particles<Real, Dim>& P, const VectorId<Dim>& xs) {
    if (Distribution<Real, Dim>* D = P.distribution()) return prepare_distributed(P, xs, *D);
    const auto xp = const_positions(P, xs);
    const bool start = step_started_ || !sorted_;
    const bool check = !start && rebuild_ == Rebuild::automatic;
    step_started_ = false;
    if (check && keeps_sort(cells_->max_displacement(xp))) return false;
    wrap(P, xs);
    P.apply(cells_->build(xp, P.size(), P.size()), start);
    sorted_ = true;
    ++sorts_;
    set_list_skin(start);
    check_clumping();
    return true;
  }

  // The lists' widenings so far (a particle beyond list_skin/2: "Lists" above).
  long list_widenings() const { return widenings_; }
  Real list_skin() const { return cells_->list_skin(); }

  static constexpr std::size_t clump_factor = 8, clump_margin = 32;
  // The most particles one cell held at the first sort, and at the last.
  std::size_t first_largest_cell() const { return first_largest_; }
  std::size_t largest_cell() const { return largest_; }

  // <grad p> and <div u> of the fields at positions x (which prepare() has seen); distributed, the
  // ghosts of x, u, vol and p are refreshed first.
  template <class Kernel>
  void sweep(const Kernel& kernel, Particles<Real, Dim>& P, const VectorId<Dim>& x, const VectorId<Dim>& u,
             FieldId vol, FieldId p, const VectorId<Dim>& grad, FieldId div) {
    if (Distribution<Real, Dim>* D = P.distribution()) {
      std::vector<FieldId> in(x.begin(), x.end());
      in.insert(in.end(), u.begin(), u.end());
      in.push_back(vol);
      in.push_back(p);
      D->refresh(P, in);
    }
    const auto& C = P;
    ParticleView<Real, Dim> view;
    view.n_owned = P.size();
    view.n_total = P.n_total();
    RateView<Real, Dim> out;
    for (int d = 0; d < Dim; ++d) {
      view.x[d] = const_cast<Real*>(C[x[d]]);
      view.u[d] = const_cast<Real*>(C[u[d]]);
      out.grad[d] = P[grad[d]];
    }
    view.vol = const_cast<Real*>(C[vol]);
    view.p = const_cast<Real*>(C[p]);
    out.div = P[div];
    if (view.n_owned > 0) timed_sweep(kernel, view, out);
    ++sweeps_;
  }

  // The same on arrays of n particles (one rank, no ghosts).
  template <class Kernel>
  void sweep(const Kernel& kernel, const std::array<const Real*, Dim>& x, const std::array<const Real*, Dim>& u,
             const Real* vol, const Real* p, const std::array<Real*, Dim>& grad, Real* div, std::size_t n) {
    ParticleView<Real, Dim> in;
    in.n_owned = in.n_total = n;
    RateView<Real, Dim> out;
    for (int d = 0; d < Dim; ++d) {
      in.x[d] = const_cast<Real*>(x[d]);
      in.u[d] = const_cast<Real*>(u[d]);
      out.grad[d] = grad[d];
    }
    in.vol = const_cast<Real*>(vol);
    in.p = const_cast<Real*>(p);
    out.div = div;
    timed_sweep(kernel, in, out);
    ++sweeps_;
  }

  long sweeps() const { return sweeps_; }
  // Wall time in the sweeps themselves (without the ghost refresh), since construction.
  double sweep_seconds() const { return sweep_s_; }
  long sorts() const { return sorts_; }

  // Every pair of owned particles within the kernel's support at positions x, which the last
  // sort must have seen (neighbour_pairs above).
  NeighbourPairs<Dim> pairs(const std::array<const Real*, Dim>& x, std::size_t n) const {
    return neighbour_pairs<Real, Dim>(*cells_, x, n, double(options_.radius));
  }
  void pairs(const std::array<const Real*, Dim>& x, std::size_t n, NeighbourPairs<Dim>& out) const {
    neighbour_pairs<Real, Dim>(*cells_, x, n, double(options_.radius), out);
  }

 private:
  // The integrators check their states themselves (every mid state and every step end), so the
  // sweep checks only the structure.
  template <class Kernel>
  void timed_sweep(const Kernel& kernel, const ParticleView<Real, Dim>& in, const RateView<Real, Dim>& out) {
    const auto t0 = std::chrono::steady_clock::now();
    grad_div(SimdPath{}, *cells_, kernel, in, out, InputCheck::structure);
    sweep_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  static std::array<const Real*, Dim> const_positions(const Particles<Real, Dim>& P, const VectorId<Dim>& xs) {
    return P[xs];
  }

  bool prepare_distributed(Particles<Real, Dim>& P, const VectorId<Dim>& xs, Distribution<Real, Dim>& D) {
    const Communicator& comm = P.comm();
    const bool start = step_started_ || !sorted_;
    const bool check = !start && rebuild_ == Rebuild::automatic;
    step_started_ = false;
    // Every rank's largest displacement: a ghost's is its owner's (ghosts are refreshed later).
    if (check && keeps_sort(Real(comm.max(double(cells_->max_displacement(const_positions(P, xs)))))))
      return false;
    wrap(P, xs);
    if (start) D.migrate(P, xs);
    D.build_halo(P, xs, double(options_.radius) + double(options_.skin));
    const std::vector<std::size_t>* perm = nullptr;
    collectively(comm, [&] { perm = &cells_->build(const_positions(P, xs), P.size(), P.n_total()); });
    P.apply(*perm, start);
    D.reordered(*perm, P.size());
    sorted_ = true;
    ++sorts_;
    set_list_skin(start);
    collectively(comm, [&] { check_clumping(); });
    return true;
  }

  // At a sort: the lists' skin ("Lists" above), from the motion seen since the sort before.
  void set_list_skin(bool step_start) {
    Real s = options_.skin;
    if (lists_ == ListReach::tight && step_start && rebuild_ == Rebuild::automatic && observed_ >= Real(0))
      s = std::min(options_.skin, std::max(options_.skin / Real(32), Real(4) * observed_));
    cells_->set_list_skin(s);
    observed_ = Real(0);
  }

  // Whether the last sort still holds for particles that moved at most `moved` from it (NaN: no);
  // if it does, the motion is recorded and the lists are widened if a particle outran them.
  bool keeps_sort(Real moved) {
    if (!(moved <= Real(0.5) * options_.skin)) return false;
    observed_ = std::max(observed_, moved);
    if (!(moved <= Real(0.5) * cells_->list_skin())) {
      cells_->set_list_skin(options_.skin);
      ++widenings_;
    }
    return true;
  }

  void check_clumping() {
    std::size_t largest = 0, where = 0;
    for (std::size_t c = 0; c < cells_->num_cells(); ++c) {
      const auto [b, e] = cells_->owned_particles(c);
      if (e - b > largest) {
        largest = e - b;
        where = c;
      }
    }
    largest_ = largest;
    if (first_largest_ == 0) first_largest_ = largest;
    if (largest > clump_factor * first_largest_ + clump_margin) {
      const auto g = cells_->grid();
      std::string at;
      for (int d = 0; d < Dim; ++d) {
        at += (d ? ", " : "") + std::to_string(where % g[d]);
        where /= g[d];
      }
      throw std::domain_error(fmt::format(
          "particles clumped: neighbour cell ({}) holds {} particles, {:.0f} times the {} of the fullest cell at "
          "the first sort (a sweep would cost O(N^2))",
          at, largest, double(largest) / double(first_largest_), first_largest_));
    }
  }

  // On periodic axes, subtracts from every position field of particle i the whole periods that
  // bring xs_i into [lo, hi). Where rounding leaves xs_i an ulp below lo, only xs_i moves to lo
  // (the fields then differ by that ulp, never by a period). Non-finite positions are left for
  // build() to report.
  void wrap(Particles<Real, Dim>& P, const VectorId<Dim>& xs) const {
    bool any = false;
    for (int d = 0; d < Dim; ++d) any = any || options_.boundary[d] == Boundary::periodic;
    if (!any) return;
    bool registered = false;
    for (const VectorId<Dim>& v : P.positions()) registered = registered || v[0].index == xs[0].index;
    if (!registered)
      throw std::logic_error("the neighbour search sorts on a field not registered as positions");
    const long long n = (long long)P.size();
    for (int d = 0; d < Dim; ++d) {
      if (options_.boundary[d] != Boundary::periodic) continue;
      const Real lo = options_.lo[d], hi = options_.hi[d], length = hi - lo;
      Real* s = P[xs[d]];
      std::vector<Real*> others;
      for (const VectorId<Dim>& v : P.positions())
        if (v[d].index != xs[d].index) others.push_back(P[v[d]]);
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < n; ++i) {
        const Real xi = s[i];
        if (!(xi < lo || xi >= hi) || !std::isfinite(xi)) continue;
        Real shift = length * std::floor((xi - lo) / length);
        if (xi - shift >= hi) shift += length;  // the quotient rounded down at the seam
        for (Real* f : others) f[i] -= shift;
        const Real w = xi - shift;
        s[i] = w < lo ? lo : w;
      }
    }
  }

  CellListOptions<Real, Dim> options_;
  Rebuild rebuild_;
  ListReach lists_;
  Real observed_ = Real(-1);  // largest displacement since the last sort; < 0 before the first
  long widenings_ = 0;
  std::size_t first_largest_ = 0, largest_ = 0;
  std::unique_ptr<CellList<Real, Dim>> cells_;
  bool sorted_ = false;
  bool step_started_ = true;
  long sweeps_ = 0, sorts_ = 0;
  double sweep_s_ = 0;
};

// Particles with no other particle within radius (the kernel's support): they would never
// interact. Returns how many, and the first (in the given order) in *first. With ghosts
// (n_total > n: [n, n_total) are other ranks' particles) only the n owned ones are counted.
template <class Real, int Dim>
std::size_t count_isolated(const std::array<const Real*, Dim>& x, std::size_t n, std::size_t n_total,
                           const CellListOptions<Real, Dim>& options, std::size_t* first = nullptr) {
  if (n == 0) return 0;
  CellList<Real, Dim> cells(options);
  const std::vector<std::size_t> perm = cells.build(x, n, n_total);
  std::array<std::vector<Real>, Dim> xs;
  for (int d = 0; d < Dim; ++d) {
    xs[d].resize(n_total);
    for (std::size_t i = 0; i < n_total; ++i) xs[d][i] = x[d][perm[i]];
  }
  const double r2max = double(options.radius) * double(options.radius);
  std::vector<char> alone(n, 1);
  std::vector<CellRange<Real, Dim>> ranges;
  for (std::size_t c = 0; c < cells.num_cells(); ++c) {
    const auto [b, e] = cells.owned_particles(c);
    if (b == e) continue;
    cells.candidate_ranges(c, ranges);
    for (std::size_t i = b; i < e; ++i)
      for (const auto& r : ranges) {
        for (std::size_t j = r.begin; j < r.end && alone[i]; ++j) {
          if (j == i) continue;
          double r2 = 0;
          for (int d = 0; d < Dim; ++d) {
            const double dx = double(xs[d][i]) - double(r.shift[d]) - double(xs[d][j]);
            r2 += dx * dx;
          }
          if (r2 < r2max) alone[i] = 0;
        }
        if (!alone[i]) break;
      }
  }
  std::size_t count = 0, first_original = n;
  for (std::size_t i = 0; i < n; ++i)
    if (alone[i]) {
      ++count;
      first_original = std::min(first_original, perm[i]);
    }
  if (first) *first = first_original;
  return count;
}

template <class Real, int Dim>
std::size_t count_isolated(const std::array<const Real*, Dim>& x, std::size_t n, const CellListOptions<Real, Dim>& options,
                           std::size_t* first = nullptr) {
  return count_isolated<Real, Dim>(x, n, n, options, first);
}

}  // namespace impsph
