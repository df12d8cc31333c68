#pragma once
// The model's options: which equation of state, and the EOS parameters. An EOS with a parameter
// adds its member and its row here.
#include <cmath>
#include <string>
#include <vector>

#include "options/options.hpp"

namespace impsph {

struct ModelSettings {
  std::string eos = "linear";
  double gamma = 7;  // tait: p = B ((rho/rho0)^gamma - 1)
};

std::vector<std::string> eos_names();

inline const options::Table<ModelSettings>& model_options() {
  using S = ModelSettings;
  static const options::Table<S> rows = [] {
    options::Table<S> t;
    t.push_back(options::choice("eos", &S::eos, options::same_names(eos_names()), "equation of state"));
    t.push_back(options::number("gamma", &S::gamma, "tait: the exponent gamma")
                    .require<double>([](double v) { return std::isfinite(v) && v > 1; }, "be a finite number > 1")
                    // Liquids have gamma near 7. Far above, (rho/rho0)^gamma and the EOS's series
                    // overflow at the smallest density change, and every residual is NaN.
                    .require<double>([](double v) { return !(v > 100); },
                                     "be at most 100 (liquids: about 7; larger ones overflow the EOS)")
                    .when_given([](const S& s) {
                      return s.eos == "tait" ? std::string() : "--gamma applies to --eos tait, not " + s.eos;
                    }));
    return t;
  }();
  return rows;
}

}  // namespace impsph
