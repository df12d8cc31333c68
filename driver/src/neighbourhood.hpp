#pragma once
// The cell list's life cycle during a run and the fused operator sweep.
//
// prepare(x) is called before every rate sweep with the positions the sweep will use. At the
// first sweep of a step it always sorts (so a run restarted at a step boundary repeats the same
// sorts and stays bit-identical); later it sorts again only if a particle moved more than
// skin/2 since the last sort (or always, for testing). Sorting reorders every registered field.
#include <array>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <vector>

#include "config.hpp"
#include "impsph/cell_list.hpp"
#include "impsph/operators.hpp"
#include "impsph/wendland.hpp"
#include "state.hpp"

namespace impsph {

template <class Real, int Dim>
class Neighbourhood {
 public:
  Neighbourhood(Real h, Real skin, int cells_per_radius, Rebuild rebuild)
      : kernel_(h), rebuild_(rebuild) {
    options_.radius = kernel_.support;
    options_.skin = skin;
    options_.cells_per_radius = cells_per_radius;
  }

  void register_field(AlignedVector<Real>& f) { fields_.push_back(&f); }
  void register_ids(std::vector<std::uint32_t>& ids) { ids_ = &ids; }
  void start_step() { step_started_ = true; }

  // Makes the cell list valid for positions x (sorting, and permuting x and all registered fields,
  // if needed). Returns true if it sorted.
  bool prepare(Vectors<Real, Dim>& x) {
    std::array<const Real*, Dim> xp;
    for (int d = 0; d < Dim; ++d) xp[d] = x[d].data();
    const bool need = !cells_ || step_started_ || rebuild_ == Rebuild::always || !cells_->still_valid(xp);
    step_started_ = false;
    if (!need) return false;
    if (!cells_) cells_ = std::make_unique<CellList<Real, Dim>>(options_);
    ParticleView<Real, Dim> view;
    view.n_owned = view.n_total = x[0].size();
    for (int d = 0; d < Dim; ++d) view.x[d] = x[d].data();
    cells_->sort(view);
    for (auto* f : fields_) {
      bool is_position = false;
      for (int d = 0; d < Dim; ++d) is_position = is_position || f == &x[d];
      if (!is_position) cells_->permute(f->data());  // sort() has reordered x itself
    }
    if (ids_) cells_->permute(ids_->data());
    ++sorts_;
    return true;
  }

  // <grad p> and <div u> at positions x (which prepare() has seen).
  void sweep(const Vectors<Real, Dim>& x, const Vectors<Real, Dim>& u,
             const AlignedVector<Real>& vol, const AlignedVector<Real>& p,
             Vectors<Real, Dim>& grad, AlignedVector<Real>& div) {
    ParticleView<Real, Dim> in;
    in.n_owned = in.n_total = x[0].size();
    RateView<Real, Dim> out;
    for (int d = 0; d < Dim; ++d) {
      in.x[d] = const_cast<Real*>(x[d].data());
      in.u[d] = const_cast<Real*>(u[d].data());
      out.grad[d] = grad[d].data();
    }
    in.vol = const_cast<Real*>(vol.data());
    in.p = const_cast<Real*>(p.data());
    out.div = div.data();
    // The integrators check their states themselves (every mid state and every step end).
    grad_div(SimdPath{}, *cells_, kernel_, in, out, InputCheck::structure);
    ++sweeps_;
  }

  const WendlandC2<Real, Dim>& kernel() const { return kernel_; }
  long sweeps() const { return sweeps_; }
  long sorts() const { return sorts_; }

 private:
  WendlandC2<Real, Dim> kernel_;
  CellListOptions<Real, Dim> options_;
  Rebuild rebuild_;
  std::unique_ptr<CellList<Real, Dim>> cells_;
  std::vector<AlignedVector<Real>*> fields_;
  std::vector<std::uint32_t>* ids_ = nullptr;
  bool step_started_ = true;
  long sweeps_ = 0, sorts_ = 0;
};

}  // namespace impsph
