#pragma once
// The scenes' options. A scene with a parameter of its own adds its member and its row here (and
// names it among its own options in scenes/registry.cpp, so that other scenes refuse it).
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "options/options.hpp"

namespace impsph {

struct SceneParams {
  std::string name = "normal-impact";
  int dim = 2;
  int nx = 20;              // particles across the box
  double hdx = 2.0;         // h / dx
  double mach = 0.1;        // U / c0
  double amplitude = 1e-3;  // acoustic-wave: velocity amplitude over c0
  int mode = 1;             // acoustic-wave: wavenumber index, k = 2 pi mode / box
};

std::vector<std::string> scene_names();
// "" if the scene p.name may take the option (it owns it, or no scene does); otherwise the
// message that names the scenes it applies to.
std::string scene_option_error(const SceneParams& p, const std::string& option);

inline const options::Table<SceneParams>& scene_options() {
  using S = SceneParams;
  static const options::Table<S> rows = [] {
    options::Table<S> t;
    auto scene = options::choice("scene", &S::name, options::same_names(scene_names()), "scene to run");
    scene.positional = true;
    t.push_back(scene);
    t.push_back(options::number("dim", &S::dim, "dimension").require<long long>([](long long v) { return v == 2 || v == 3; },
                                                                                   "be 2 or 3"));
    t.push_back(options::number("nx", &S::nx, "particles across the box (normal-impact: even)")
                    .require<long long>([](long long v) { return v >= 2; }, "be >= 2")
                    .check([](const S& s) { return std::pow(double(s.nx), s.dim) < 2e9; },
                           [](const S& s) {
                             return fmt::format("--nx {} in {}D gives {:.3g} particles, more than impsph indexes (2e9)",
                                                s.nx, s.dim, std::pow(double(s.nx), s.dim));
                           }));
    t.push_back(options::number("hdx", &S::hdx, "smoothing length over particle spacing")
                    .require<double>([](double v) { return v > 0; }, "be > 0")
                    .require<double>([](double v) { return v <= 16; }, "be at most 16"));
    t.push_back(options::number("mach", &S::mach, "Mach number U / c0 (acoustic-wave: c0 = 1 / mach)")
                    .require<double>([](double v) { return v > 0 && v < 1; }, "be in (0, 1)"));
    // Options one scene owns: refused, when given, with any other scene.
    const auto owned = [](const char* option) {
      return [option](const S& s) { return scene_option_error(s, option); };
    };
    t.push_back(options::number("amplitude", &S::amplitude, "acoustic-wave: velocity amplitude over c0")
                    .require<double>([](double v) { return v > 0 && v <= 0.1; }, "be in (0, 0.1]")
                    .when_given(owned("amplitude")));
    t.push_back(options::number("mode", &S::mode, "acoustic-wave: wavenumber index (k = 2 pi mode / box)")
                    .require<long long>([](long long v) { return v >= 1; }, "be >= 1")
                    .when_given(owned("mode")));
    return t;
  }();
  return rows;
}

}  // namespace impsph
