#include "vigil/pipeline/scenario_presets.h"

namespace vigil {
namespace {

// scenarios.md §2 city_images: north-west, straight and level at 150 m AGL (the straight_level
// default) over the synthetic city, no biases, images rendered from the truth. The filter starts
// at the true state by default (run.perturb_initial_state = false, zero bias estimates = truth).
std::vector<std::string> CitySets(double duration_s, double gps_until_s) {
  return {"sim.trajectory.heading_deg=315",
          "sim.trajectory.duration_s=" + std::to_string(duration_s),
          "sim.imu.initial_beta_a=[0, 0, 0]", "sim.imu.initial_beta_w=[0, 0, 0]",
          "sim.gps.available_until_s=" + std::to_string(gps_until_s),
          // No GPS to start from in flight: the paper's image run starts at the true state.
          "run.init_source=truth", "images.source=render", "images.render.world=city",
          // Buildings of 5-40 m seen from 150 m are far from one plane: the front end's
          // preference for a homography (meant for flat ground) would reject every track on
          // a roof as an outlier (two thirds of the tracks; drift 1.15 % instead of 0.36 %).
          "images.frontend.select_planar_model=false"};
}

}  // namespace

const std::vector<ScenarioPreset>& ScenarioPresets() {
  static const std::vector<ScenarioPreset> presets = {
      {"city_images", "straight_level", CitySets(10.0, 0.0),
       "10 s north-west over the rendered city, no GPS, no biases (the paper's image run)"},
      {"city_images_long", "straight_level", CitySets(120.0, 30.0),
       "120 s north-west over the rendered city, GPS for the first 30 s, no biases"},
  };
  return presets;
}

const ScenarioPreset* FindScenarioPreset(const std::string& name) {
  for (const ScenarioPreset& p : ScenarioPresets()) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

}  // namespace vigil
