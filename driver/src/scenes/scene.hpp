#pragma once
// Scenes. A scene is one file in scenes/ with a function that turns SceneParams into a Scene:
// its particles (given one at a time, in double precision), the boundaries of its box, the
// forces it needs, its units, and the exact solution it is measured against if it has one.
// scenes/registry.cpp lists them by name, with the scene options each one owns. A scene checks
// its own parameters: for a combination it cannot set up it throws std::invalid_argument.
#include <array>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "impsph/cell_list.hpp"
#include "model/terms.hpp"
#include "particles/settings.hpp"  // the Domain
#include "scenes/params.hpp"

namespace impsph {

// The fields at one place: velocity, and the density, or (rho = 0) the pressure, whose density
// the model's EOS gives (p = 0: rho0).
struct PointState {
  std::array<double, 3> u{};
  double rho = 0;
  double p = 0;
};

struct ParticleInit : PointState {
  std::array<double, 3> x{};
  double volume = 0;  // the mass is the density times this
};

// A solution a run is measured against (error.csv): the fields at position x and time t, and the
// scales the errors are relative to. A scene without one leaves `at` empty.
struct ExactSolution {
  std::function<PointState(const std::array<double, 3>& x, double t)> at;
  double u_scale = 1;    // the RMS of the exact velocity (at its peak, if it varies)
  double rho_scale = 1;  // the RMS of the exact rho - rho0 (likewise)
  explicit operator bool() const { return bool(at); }
};

struct Scene {
  std::size_t count = 0;
  std::function<ParticleInit(std::size_t)> particle;  // the q-th particle, q < count
  double dx = 0, h = 0;                              // spacing and smoothing length
  double c0 = 0, rho0 = 0;                           // the EOS's reference sound speed and density
  double length = 1;                                 // time unit of --t-end and t_c0: length / c0
  Terms terms;                                       // the forces the scene needs
  Domain domain;                                     // boundaries per axis (open by default), box
  ExactSolution exact;                               // none by default
  // The scale of |rho - rho0| / rho0 its flow makes, proportional to Ma^perturbation_mach_power
  // (0: set by another parameter): what the working precision must resolve.
  double perturbation = 0;
  int perturbation_mach_power = 0;
};

// A scene of nx^dim particles across a box of length 1 (also the time unit's length): spacing,
// smoothing length and count. The scene adds its units, terms, box, particles and solution.
inline Scene unit_box_lattice(int dim, int nx, double hdx) {
  Scene sc;
  sc.dx = 1.0 / nx;
  sc.h = hdx * sc.dx;
  sc.length = 1.0;
  sc.count = 1;
  for (int d = 0; d < dim; ++d) sc.count *= std::size_t(nx);
  return sc;
}

// The lattice indices of particle q of an nx^dim lattice, axis 0 fastest.
inline std::array<std::size_t, 3> lattice_index(std::size_t q, int nx, int dim) {
  std::array<std::size_t, 3> i{};
  for (int d = 0; d < dim; ++d) {
    i[std::size_t(d)] = q % std::size_t(nx);
    q /= std::size_t(nx);
  }
  return i;
}

// The box [lo, hi)^dim, periodic on every axis.
inline Domain periodic_box(int dim, double lo, double hi) {
  Domain b;
  for (int d = 0; d < dim; ++d) {
    b.boundary[std::size_t(d)] = Boundary::periodic;
    b.lo[std::size_t(d)] = lo;
    b.hi[std::size_t(d)] = hi;
  }
  return b;
}

struct SceneEntry {
  const char* name;
  const char* description;
  Scene (*make)(const SceneParams&);
  std::vector<std::string> own_options;  // scene options only this scene takes (refused with others)
};
const std::vector<SceneEntry>& scenes();
// Throws std::invalid_argument for an unknown name, or parameters the scene cannot set up.
Scene make_scene(const SceneParams& p);

}  // namespace impsph
