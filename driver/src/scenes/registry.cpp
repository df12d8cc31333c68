#include <stdexcept>

#include "scenes/scene.hpp"

namespace impsph {

Scene normal_impact(const SceneParams&);
Scene acoustic_wave(const SceneParams&);
Scene taylor_green(const SceneParams&);

const std::vector<SceneEntry>& scenes() {
  static const std::vector<SceneEntry> list = {
      {"normal-impact", "two halves of a square of fluid hitting each other head on", normal_impact, {}},
      {"acoustic-wave", "a standing sound wave in a periodic box", acoustic_wave, {"amplitude", "mode"}},
      {"taylor-green", "the inviscid Taylor-Green vortex in the periodic unit square", taylor_green, {}},
  };
  return list;
}

std::vector<std::string> scene_names() {
  std::vector<std::string> n;
  for (const auto& s : scenes()) n.push_back(s.name);
  return n;
}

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
