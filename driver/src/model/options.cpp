#include <stdexcept>

#include "model/model.hpp"

namespace impsph {

const options::Table<ModelSettings>& model_options() {
  using S = ModelSettings;
  static const options::Table<S> rows = [] {
    options::Table<S> t;
    t.push_back(options::choice("eos", &S::eos, options::same_names(eos_names()), "equation of state"));
    return t;
  }();
  return rows;
}

void check_supported(const Terms& t) {
  if (!t.pressure || t.viscosity || t.gravity || t.boundaries)
    throw std::invalid_argument("the scene needs terms impsph does not model (only pressure forces are)");
}

}  // namespace impsph
