#pragma once
// The forces a scene needs (scenes/scene.hpp asks, the model answers): a leaf, so that a scene
// sees what it may ask for without the model and its neighbour search.
namespace impsph {

// The model refuses a scene that needs more than it has.
struct Terms {
  bool pressure = true;
  bool viscosity = false;
  bool gravity = false;
  bool boundaries = false;
};

}  // namespace impsph
