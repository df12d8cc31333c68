#pragma once
// The space particles live in (periodic axes and their box) and axis-aligned boxes in it, with
// distances that take the periodic images into account.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace impsph::mpi {

template <class Real, int Dim>
struct Space {
  std::array<bool, Dim> periodic{};  // per axis
  std::array<Real, Dim> lo{}, hi{};  // the box of the periodic axes (positions wrapped into [lo, hi))
};

template <class Real, int Dim>
struct Box {
  std::array<Real, Dim> lo, hi;
  // An empty box (lo > hi): nothing is near it.
  static Box empty() {
    Box b;
    b.lo.fill(std::numeric_limits<Real>::infinity());
    b.hi.fill(-std::numeric_limits<Real>::infinity());
    return b;
  }
  bool is_empty() const {
    for (int d = 0; d < Dim; ++d)
      if (!(lo[d] <= hi[d])) return true;
    return false;
  }
  void add(const std::array<Real, Dim>& p) {
    for (int d = 0; d < Dim; ++d) {
      lo[d] = std::min(lo[d], p[d]);
      hi[d] = std::max(hi[d], p[d]);
    }
  }
};

// Gap between the intervals [a0, a1] and [b0, b1] along an axis (0 if they overlap), over the
// periodic images of the second when the axis is periodic with period L > 0.
inline double interval_gap(double a0, double a1, double b0, double b1, double L) {
  const auto gap = [&](double s) { return std::max({b0 + s - a1, a0 - (b1 + s), 0.0}); };
  if (!(L > 0)) return gap(0);
  return std::min({gap(-L), gap(0), gap(L)});
}

// Squared distance between a point and a box (periodic images included); infinite for an empty box.
template <class Real, int Dim>
double distance2(const std::array<Real, Dim>& p, const Box<Real, Dim>& b, const Space<Real, Dim>& s) {
  if (b.is_empty()) return std::numeric_limits<double>::infinity();
  double r2 = 0;
  for (int d = 0; d < Dim; ++d) {
    const double L = s.periodic[d] ? double(s.hi[d]) - double(s.lo[d]) : 0.0;
    const double g = interval_gap(double(p[d]), double(p[d]), double(b.lo[d]), double(b.hi[d]), L);
    r2 += g * g;
  }
  return r2;
}

// Squared distance between two boxes (periodic images included); infinite if either is empty.
template <class Real, int Dim>
double distance2(const Box<Real, Dim>& a, const Box<Real, Dim>& b, const Space<Real, Dim>& s) {
  if (a.is_empty() || b.is_empty()) return std::numeric_limits<double>::infinity();
  double r2 = 0;
  for (int d = 0; d < Dim; ++d) {
    const double L = s.periodic[d] ? double(s.hi[d]) - double(s.lo[d]) : 0.0;
    const double g = interval_gap(double(a.lo[d]), double(a.hi[d]), double(b.lo[d]), double(b.hi[d]), L);
    r2 += g * g;
  }
  return r2;
}

}  // namespace impsph::mpi
