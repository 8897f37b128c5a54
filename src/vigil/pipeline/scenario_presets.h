// Named scenario presets: a scenario name that is not a simulator shape but a simulator scenario
// plus config assignments (e.g. city_images = straight_level heading north-west over the
// rendered city). The CLI applies a preset's assignments after the --config files and before the
// user's --set assignments (so the user can still override each value), then sets sim.scenario to
// the preset's base scenario; resolved_config.yaml therefore shows the effective values.
#pragma once

#include <string>
#include <vector>

namespace vigil {

struct ScenarioPreset {
  std::string name;               ///< what --scenario accepts, e.g. "city_images"
  std::string base_scenario;      ///< the simulator scenario it flies (SimOptions::scenario)
  std::vector<std::string> sets;  ///< "key=value" assignments, as for --set
  std::string description;
};

/// Every preset (scenarios.md §2): city_images (10 s, north-west, 150 m AGL over the rendered
/// city, no GPS, no biases, started from the truth) and city_images_long (120 s, GPS for the
/// first 30 s).
const std::vector<ScenarioPreset>& ScenarioPresets();

/// The preset of that name, or nullptr.
const ScenarioPreset* FindScenarioPreset(const std::string& name);

}  // namespace vigil
