#pragma once
// The simulated state: particle fields in structure-of-arrays form plus the step bookkeeping.
// Particles are kept in cell order (the neighbour search reorders them); id maps back.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "impsph/aligned.hpp"

namespace impsph {

// One array per vector component. Dim is never deduced from this type (std::array's size is a
// size_t), only from the class it is used with.
template <class Real, int Dim>
using Vectors = std::array<AlignedVector<Real>, std::size_t(Dim)>;

template <class Real, int Dim>
struct State {
  std::size_t n = 0;
  Vectors<Real, Dim> x, u;
  AlignedVector<Real> rho, m;
  std::vector<std::uint32_t> id;  // index in the scene's original order

  long step = 0;
  double t = 0;
  double ek_int = 0, ec_int = 0;  // E_0 plus the integrated powers

  void resize(std::size_t count) {
    n = count;
    for (int d = 0; d < Dim; ++d) {
      x[d].assign(n, Real(0));
      u[d].assign(n, Real(0));
    }
    rho.assign(n, Real(0));
    m.assign(n, Real(0));
    id.resize(n);
    for (std::size_t i = 0; i < n; ++i) id[i] = std::uint32_t(i);
  }
};

}  // namespace impsph
