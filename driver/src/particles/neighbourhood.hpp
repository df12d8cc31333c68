#pragma once
// The cell list's life cycle during a run, and the operator sweep.
//
// prepare() is called before every rate sweep with the positions the sweep will use (a field of
// the particles: the state's, or a mid-point or stage copy). At the first sweep of a step it
// always sorts (so a run restarted at a step boundary repeats the same sorts and stays
// bit-identical); later only when a particle moved more than skin/2 since the last sort (or
// always, for testing). A sort hands its cell order to the particles, which apply it to every
// field at once.
#include <array>
#include <memory>
#include <string>

#include "impsph/cell_list.hpp"
#include "impsph/operators.hpp"
#include "particles/settings.hpp"
#include "particles/particles.hpp"

namespace impsph {

template <class Real, int Dim>
class Neighbourhood {
 public:
  // radius: the kernel's support; h: the unit of the skin.
  Neighbourhood(Real radius, double h, const NeighbourSettings& s) : rebuild_(s.rebuild) {
    options_.radius = radius;
    options_.skin = Real(s.skin * h);
    options_.cells_per_radius = s.cells_per_radius;
  }

  void start_step() { step_started_ = true; }

  // Makes the cell list valid for the positions xs; returns true if it sorted.
  bool prepare(Particles<Real, Dim>& P, const VectorId<Dim>& xs) {
    const auto xp = const_positions(P, xs);
    const bool need = !cells_ || step_started_ || rebuild_ == Rebuild::always || !cells_->still_valid(xp);
    step_started_ = false;
    if (!need) return false;
    if (!cells_) cells_ = std::make_unique<CellList<Real, Dim>>(options_);
    P.apply(cells_->build(xp, P.size(), P.size()));
    ++sorts_;
    return true;
  }

  // <grad p> and <div u> of the fields at positions x (which prepare() has seen).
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
    // The integrators check their states themselves (every mid state and every step end).
    grad_div(SimdPath{}, *cells_, kernel, in, out, InputCheck::structure);
    ++sweeps_;
  }

  long sweeps() const { return sweeps_; }
  long sorts() const { return sorts_; }

 private:
  static std::array<const Real*, Dim> const_positions(const Particles<Real, Dim>& P, const VectorId<Dim>& xs) {
    return P[xs];
  }

  CellListOptions<Real, Dim> options_;
  Rebuild rebuild_;
  std::unique_ptr<CellList<Real, Dim>> cells_;
  bool step_started_ = true;
  long sweeps_ = 0, sorts_ = 0;
};

}  // namespace impsph
