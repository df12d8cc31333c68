#pragma once
// What an equation of state is built from: the scene's reference sound speed and density, and
// the model's options.
#include "model/settings.hpp"

namespace impsph {

struct EosParams {
  double c0 = 1;    // reference speed of sound
  double rho0 = 1;  // reference density: p(rho0) = 0
  ModelSettings settings;
};

}  // namespace impsph
