#pragma once
// Structure-of-arrays particle data.
//
// ParticleView is a set of non-owning pointers: the operators only ever see views, so a host code
// can hand in its own arrays without a copy. ParticleArrays owns aligned storage and gives a view.
// Particles [0, n_owned) are computed; [n_owned, n_total) are read-only ghosts (e.g. halo
// particles of a domain decomposition) that only contribute as neighbours.
#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>

#include "impsph/aligned.hpp"

namespace impsph {

template <class Real, int Dim>
struct ParticleView {
  static_assert(Dim == 2 || Dim == 3, "impsph supports 2D and 3D");
  std::size_t n_owned = 0;
  std::size_t n_total = 0;
  std::array<Real*, Dim> x{};  // positions
  std::array<Real*, Dim> u{};  // velocities
  Real* rho = nullptr;         // density
  Real* m = nullptr;           // mass
  Real* vol = nullptr;         // volume V = m / rho, the weight of both operators
  Real* p = nullptr;           // pressure
};

// Where the operators write: length n_owned (ghosts get no output).
template <class Real, int Dim>
struct RateView {
  std::array<Real*, Dim> grad{};  // <grad p>
  Real* div = nullptr;            // <div u>
};

template <class Real, int Dim>
class ParticleArrays {
 public:
  ParticleArrays() = default;
  explicit ParticleArrays(std::size_t n_owned, std::size_t n_ghost = 0) { resize(n_owned, n_ghost); }

  void resize(std::size_t n_owned, std::size_t n_ghost = 0) {
    n_owned_ = n_owned;
    n_total_ = n_owned + n_ghost;
    for (auto& f : x) f.assign(n_total_, Real(0));
    for (auto& f : u) f.assign(n_total_, Real(0));
    for (auto* f : {&rho, &m, &vol, &p}) f->assign(n_total_, Real(0));
  }

  std::size_t n_owned() const { return n_owned_; }
  std::size_t n_total() const { return n_total_; }

  ParticleView<Real, Dim> view() {
    ParticleView<Real, Dim> v;
    v.n_owned = n_owned_;
    v.n_total = n_total_;
    for (int d = 0; d < Dim; ++d) {
      v.x[d] = x[d].data();
      v.u[d] = u[d].data();
    }
    v.rho = rho.data();
    v.m = m.data();
    v.vol = vol.data();
    v.p = p.data();
    return v;
  }

  // V = m / rho for every particle, owned and ghost.
  void update_volumes() {
    for (std::size_t i = 0; i < n_total_; ++i) vol[i] = m[i] / rho[i];
  }

  std::array<AlignedVector<Real>, Dim> x, u;
  AlignedVector<Real> rho, m, vol, p;

 private:
  std::size_t n_owned_ = 0;
  std::size_t n_total_ = 0;
};

// Output storage for the operators, sized for the owned particles.
template <class Real, int Dim>
class RateArrays {
 public:
  RateArrays() = default;
  explicit RateArrays(std::size_t n_owned) { resize(n_owned); }
  void resize(std::size_t n_owned) {
    for (auto& g : grad) g.assign(n_owned, Real(0));
    div.assign(n_owned, Real(0));
  }
  RateView<Real, Dim> view() {
    RateView<Real, Dim> v;
    for (int d = 0; d < Dim; ++d) v.grad[d] = grad[d].data();
    v.div = div.data();
    return v;
  }
  std::array<AlignedVector<Real>, Dim> grad;
  AlignedVector<Real> div;
};

}  // namespace impsph
