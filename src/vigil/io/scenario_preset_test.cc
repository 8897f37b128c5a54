// The scenario presets load through the strict config loader, as the CLI applies them.
#include <gtest/gtest.h>

#include "vigil/io/config_yaml.h"
#include "vigil/pipeline/scenario_presets.h"

namespace vigil {
namespace {

Config Resolve(const ScenarioPreset& preset, std::vector<std::string> user_sets = {}) {
  std::vector<std::string> sets = preset.sets;
  sets.insert(sets.end(), user_sets.begin(), user_sets.end());
  sets.push_back("sim.scenario=" + preset.base_scenario);
  return LoadConfig({}, sets);
}

TEST(ScenarioPresets, CityImagesIsTheTenSecondNorthWestImageRunWithoutGpsOrBiases) {
  const ScenarioPreset* preset = FindScenarioPreset("city_images");
  ASSERT_NE(preset, nullptr);
  const Config c = Resolve(*preset);
  EXPECT_EQ(c.sim.scenario, "straight_level");
  EXPECT_EQ(c.sim.trajectory.heading_deg, 315.0);
  EXPECT_EQ(c.sim.trajectory.duration_s, 10.0);
  EXPECT_EQ(c.sim.trajectory.altitude_agl_m, 150.0);
  EXPECT_EQ(c.sim.imu.initial_beta_a, Eigen::Vector3d::Zero());
  EXPECT_EQ(c.sim.imu.initial_beta_w, Eigen::Vector3d::Zero());
  EXPECT_EQ(c.sim.gps.available_until_s, 0.0);
  EXPECT_EQ(c.images.source, ImageSource::kRender);
  EXPECT_EQ(c.images.render.world, RenderWorld::kCity);
  EXPECT_FALSE(c.images.frontend.select_planar_model);  // the city is not a plane
  EXPECT_FALSE(c.run.perturb_initial_state);
}

TEST(ScenarioPresets, LongVariantFlies120SecondsWithThe30SecondGpsPhase) {
  const ScenarioPreset* preset = FindScenarioPreset("city_images_long");
  ASSERT_NE(preset, nullptr);
  const Config c = Resolve(*preset);
  EXPECT_EQ(c.sim.trajectory.duration_s, 120.0);
  EXPECT_EQ(c.sim.gps.available_until_s, 30.0);
  EXPECT_EQ(c.images.render.world, RenderWorld::kCity);
}

TEST(ScenarioPresets, UserAssignmentsOverrideThePresetAndUnknownNamesAreNotPresets) {
  const Config c = Resolve(*FindScenarioPreset("city_images"), {"sim.trajectory.duration_s=20"});
  EXPECT_EQ(c.sim.trajectory.duration_s, 20.0);
  EXPECT_EQ(FindScenarioPreset("straight_level"), nullptr);
  for (const ScenarioPreset& p : ScenarioPresets()) EXPECT_FALSE(p.description.empty());
}

}  // namespace
}  // namespace vigil
