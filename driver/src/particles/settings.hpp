#pragma once
// The neighbour search's options, and the domain it searches in.
#include <array>
#include <cmath>

#include "impsph/cell_list.hpp"
#include "options/options.hpp"

namespace impsph {

enum class Rebuild { automatic, always };
// The candidate lists' reach (particles/neighbourhood.hpp, "Lists").
enum class ListReach { tight, full };

// The boundaries of the domain per axis (open by default) and the box of the periodic ones: the
// scene's, not an option (the assembly copies the scene's here).
struct Domain {
  std::array<Boundary, 3> boundary{};
  std::array<double, 3> lo{}, hi{};
  bool periodic(int axis) const { return boundary[std::size_t(axis)] == Boundary::periodic; }
};

struct NeighbourSettings {
  double skin = 0.25;  // in units of h
  int cells_per_radius = 1;
  Rebuild rebuild = Rebuild::automatic;
  ListReach lists = ListReach::tight;
  double rebalance_threshold = 0.1;  // distributed runs: see particles/distribution.hpp
  Domain domain;  // no row: set by the assembly
};

inline const options::Table<NeighbourSettings>& neighbour_options() {
  using S = NeighbourSettings;
  static const options::Table<S> rows = [] {
    options::Table<S> t;
    t.push_back(options::number("skin", &S::skin, "search skin in units of h")
                    .require<double>([](double v) { return v >= 0 && v <= 8; }, "be in [0, 8] (units of h)"));
    t.push_back(options::number("cells-per-radius", &S::cells_per_radius, "cell subdivision k (cell edge = radius / k)")
                    .require<long long>([](long long v) { return v >= 1 && v <= 4; }, "be in [1, 4]"));
    t.push_back(options::choice("rebuild", &S::rebuild, {{"auto", Rebuild::automatic}, {"always", Rebuild::always}},
                                "re-sort only when particles moved beyond the skin, or before every sweep"));
    t.push_back(options::choice("lists", &S::lists, {{"tight", ListReach::tight}, {"full", ListReach::full}},
                                "candidate lists reaching as far as a step's motion needs (widened when a particle "
                                "outruns them), or the whole skin; the same results either way")
                    .later_addition()
                    .restartable());
    t.push_back(options::number("rebalance-threshold", &S::rebalance_threshold,
                                "under mpirun: re-partition at a step's first sort when the largest rank would hold more "
                                "than this fraction above the mean")
                    .require<double>([](double v) { return std::isfinite(v) && v >= 0; }, "be a finite number >= 0")
                    .restartable());
    return t;
  }();
  return rows;
}

}  // namespace impsph
