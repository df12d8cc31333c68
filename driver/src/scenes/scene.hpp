#pragma once
// Scenes. A scene is one file in scenes/ with a function that turns SceneParams into a Scene:
// its particles (given one at a time, in double precision), the boundaries of its box, the
// forces it needs and its units. scenes/registry.cpp lists them by name.
#include <array>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "impsph/cell_list.hpp"
#include "model/model.hpp"
#include "scenes/params.hpp"

namespace impsph {


struct ParticleInit {
  std::array<double, 3> x{}, u{};
  double rho = 0, m = 0;
};

struct Scene {
  std::size_t count = 0;
  std::function<ParticleInit(std::size_t)> particle;  // the q-th particle, q < count
  double dx = 0, h = 0;                              // spacing and smoothing length
  double c0 = 0, rho0 = 0;                           // the EOS's reference sound speed and density
  double length = 1;                                 // time unit of --t-end and t_c0: length / c0
  Terms terms;                                       // the forces the scene needs
  std::array<Boundary, 3> boundary{};                // per axis; open by default
  std::array<double, 3> lo{}, hi{};                  // the box of periodic axes
};

struct SceneEntry {
  const char* name;
  const char* description;
  Scene (*make)(const SceneParams&);
};
const std::vector<SceneEntry>& scenes();
// Throws std::invalid_argument for an unknown name.
Scene make_scene(const SceneParams& p);

}  // namespace impsph
