#pragma once
// The model's options: which equation of state, and the EOS parameters. An EOS with a parameter
// adds its member and its row here.
#include <string>
#include <vector>

#include "options/options.hpp"

namespace impsph {

struct ModelSettings {
  std::string eos = "linear";
};

std::vector<std::string> eos_names();

inline const options::Table<ModelSettings>& model_options() {
  using S = ModelSettings;
  static const options::Table<S> rows = [] {
    options::Table<S> t;
    t.push_back(options::choice("eos", &S::eos, options::same_names(eos_names()), "equation of state"));
    return t;
  }();
  return rows;
}

}  // namespace impsph
