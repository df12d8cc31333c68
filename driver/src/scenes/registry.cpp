#include <stdexcept>

#include "options/options.hpp"
#include "scenes/scene.hpp"

namespace impsph {

// The scenes, one line each: X(function (Scene NAME(const SceneParams&) in scenes/NAME.cpp), name
// (the command's scene), description, (the options only it takes)). The list, the choices and
// make_scene are made from it.
#define IMPSPH_EACH_SCENE(X)                                                                                  \
  X(normal_impact, "normal-impact", "two halves of a square of fluid hitting each other head on", ())         \
  X(acoustic_wave, "acoustic-wave", "a standing sound wave in a periodic box", ("amplitude", "mode"))          \
  X(taylor_green, "taylor-green", "the inviscid Taylor-Green vortex in the periodic unit square", ())

#define IMPSPH_SCENE_DECLARE_(MAKE, NAME, DESCRIPTION, OPTIONS) Scene MAKE(const SceneParams&);
IMPSPH_EACH_SCENE(IMPSPH_SCENE_DECLARE_)
#undef IMPSPH_SCENE_DECLARE_

const std::vector<SceneEntry>& scenes() {
#define IMPSPH_SCENE_OPTIONS_(...) {__VA_ARGS__}
#define IMPSPH_SCENE_ENTRY_(MAKE, NAME, DESCRIPTION, OPTIONS) {NAME, DESCRIPTION, MAKE, IMPSPH_SCENE_OPTIONS_ OPTIONS},
  static const std::vector<SceneEntry> list = {IMPSPH_EACH_SCENE(IMPSPH_SCENE_ENTRY_)};
#undef IMPSPH_SCENE_ENTRY_
#undef IMPSPH_SCENE_OPTIONS_
  return list;
}

std::vector<std::string> scene_names() { return options::names_of(scenes()); }

Scene make_scene(const SceneParams& p) {
  for (const auto& s : scenes())
    if (p.name == s.name) return s.make(p);
  throw std::invalid_argument("unknown scene '" + p.name + "'");
}

std::string scene_option_error(const SceneParams& p, const std::string& option) {
  std::string owners;
  for (const auto& s : scenes())
    for (const auto& o : s.own_options)
      if (o == option) {
        if (p.name == s.name) return "";
        owners += (owners.empty() ? "" : ", ") + std::string(s.name);
      }
  if (owners.empty()) return "";
  return "--" + option + " applies to the scene " + owners + ", not " + p.name;
}

}  // namespace impsph
