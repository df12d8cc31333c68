#include <stdexcept>

#include "model/model.hpp"

namespace impsph {

std::vector<std::string> eos_names() { return eos_names(Equations{}); }

void check_supported(const Terms& t) {
  if (!t.pressure || t.viscosity || t.gravity || t.boundaries)
    throw std::invalid_argument("the scene needs terms impsph does not model (only pressure forces are)");
}

}  // namespace impsph
