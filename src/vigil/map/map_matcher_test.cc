// The map matcher (map/map_matcher.h) on rendered images of a procedural world: a prior a few
// metres off is corrected to the true ground point within a fraction of a metre on the identical
// map and within the fix's covariance on a degraded one; what it must refuse, it refuses.
#include "vigil/map/map_matcher.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <vector>

#include "vigil/core/so3.h"
#include "vigil/estimator/map_update.h"
#include "vigil/map/texture_map.h"
#include "vigil/render/renderer.h"

namespace vigil {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

struct Scene {
  Scene() {
    texture = std::make_shared<GroundTexture>(ProceduralTexture(1024, 0.25, 11), 0.25,
                                              "procedural: seed 11");
    RenderOptions ro;
    ro.sensor_noise_sigma = 2.0;
    renderer = std::make_unique<GroundRenderer>(ro, Camera(co), texture);
  }
  CameraOptions co;  // 640×480, f = 400, nadir
  std::shared_ptr<const GroundTexture> texture;
  std::unique_ptr<GroundRenderer> renderer;
};

Scene& TheScene() {
  static Scene s;
  return s;
}

// The true pose: 150 m up, heading 30°, a little bank.
TruthSample TruePose() {
  TruthSample t;
  t.p_NB = Vector3d(35.0, -20.0, -150.0);
  t.q_BN = ExpQ(Vector3d(0.03, -0.02, 0.0)) * ExpQ(Vector3d(0.0, 0.0, 30.0 * 3.14159265 / 180));
  t.q_BN.normalize();
  return t;
}

EstimateSample PriorOff(const TruthSample& t, const Vector3d& dp, const Vector3d& dtheta,
                        double sigma_p, double sigma_theta) {
  EstimateSample e;
  e.p_NB = t.p_NB + dp;
  e.q_BN = (ExpQ(dtheta) * t.q_BN).normalized();
  e.P_p = Matrix3d::Identity() * sigma_p * sigma_p;
  e.P_theta = Matrix3d::Identity() * sigma_theta * sigma_theta;
  return e;
}

cv::Mat ImageAt(const TruthSample& t) {
  BodyPose pose;
  pose.R_BN = t.q_BN.toRotationMatrix();
  pose.p_NB = t.p_NB;
  return TheScene().renderer->RenderSensor(0, {pose});
}

// The error of a fix against the ground point the true pose sees along its ray.
Vector2d FixError(const MapFix& fix, const TruthSample& t) {
  NominalState x;
  x.p_NB = t.p_NB;
  x.q_BN = t.q_BN;
  return fix.ground_N.head<2>() - PredictMapFix(x, fix)->g_xy;
}

TEST(MapMatcher, CorrectsAPriorMetresOffOnTheIdenticalMap) {
  Scene& s = TheScene();
  auto map = std::make_shared<TextureMap>(s.texture, &s.renderer->world(), nullptr);
  const MapMatcher matcher(MapMatcherOptions{}, Camera(s.co), map);
  const TruthSample truth = TruePose();
  const EstimateSample prior =
      PriorOff(truth, Vector3d(8.0, -6.0, 2.0), Vector3d(0.002, -0.003, 0.004), 10.0, 0.005);
  const MapMatch m = matcher.Match(ImageAt(truth), 0, prior);
  ASSERT_TRUE(m.accepted()) << ToString(m.refusal) << " peak " << m.peak;
  // The prior's own ground point is ~10 m off; the fix is within the matching texel.
  const Vector2d g_true = m.fix.ground_N.head<2>() - FixError(m.fix, truth);
  const Vector2d prior_err = m.predicted_xy - g_true;
  EXPECT_GT(prior_err.norm(), 5.0);
  EXPECT_LT(FixError(m.fix, truth).norm(), 0.7);
  EXPECT_GT(m.peak, 0.8);
  EXPECT_GT(m.fix.R_xy.determinant(), 0.0);
  EXPECT_LT(std::sqrt(m.fix.R_xy.trace()), 3.0);
}

/// An n × n height grid at 10 m centred on N's origin, node (r, c) at height(r, c).
std::shared_ptr<const HeightGrid> GridOf(int n, const std::function<double(int, int)>& height) {
  std::vector<float> h(static_cast<std::size_t>(n * n));
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c)
      h[static_cast<std::size_t>(r * n + c)] = static_cast<float>(height(r, c));
  }
  const double half = 5.0 * (n - 1);
  return std::make_shared<const HeightGrid>(n, n, 10.0, half, -half, std::move(h), "test relief");
}

/// The scene's texture over `grid` (level ground for null): its renderer, with the scene's pixel
/// noise, and the identical map of it.
struct ReliefWorld {
  explicit ReliefWorld(std::shared_ptr<const HeightGrid> grid) {
    Scene& s = TheScene();
    RenderOptions ro;
    ro.sensor_noise_sigma = 2.0;
    ro.terrain.grid = std::move(grid);
    renderer = std::make_unique<GroundRenderer>(ro, Camera(s.co), s.texture);
    map = std::make_shared<TextureMap>(s.texture, &renderer->world(), nullptr);
  }
  std::unique_ptr<GroundRenderer> renderer;
  std::shared_ptr<TextureMap> map;
};

TEST(MapMatcher, RefinementRemovesTheParallaxOfADisplacedPriorOverRelief) {
  // 80 m of relief in hills 300 m across (10 m grid) under the same texture; the camera 200 m
  // above the ground.
  const auto grid = GridOf(
      121, [](int r, int c) { return 40.0 * std::sin(0.2 * r + 0.3) * std::cos(0.17 * c - 0.2); });
  Scene& s = TheScene();
  const ReliefWorld world(grid);
  const GroundRenderer& renderer = *world.renderer;
  const auto& map = world.map;
  TruthSample truth = TruePose();
  truth.p_NB.z() = -(renderer.world().GroundHeight(truth.p_NB.x(), truth.p_NB.y()) + 200.0);
  BodyPose pose{truth.q_BN.toRotationMatrix(), truth.p_NB};
  const cv::Mat image = renderer.RenderSensor(0, {pose});
  double err[2] = {0.0, 0.0};
  for (int passes : {0, 1}) {
    MapMatcherOptions o;
    o.refine_passes = passes;
    const MapMatcher matcher(o, Camera(s.co), map);
    double sq = 0.0;
    int k = 0;
    for (const Vector3d& dp : {Vector3d(15.0, -12.0, 4.0), Vector3d(-20.0, 6.0, -2.0),
                               Vector3d(8.0, 18.0, 0.0), Vector3d(-12.0, -14.0, 6.0)}) {
      const MapMatch m =
          matcher.Match(image, 0, PriorOff(truth, dp, Vector3d::Zero(), 10.0, 0.005));
      ASSERT_TRUE(m.accepted()) << ToString(m.refusal) << " peak " << m.peak;
      sq += FixError(m.fix, truth).squaredNorm();
      ++k;
    }
    err[passes] = std::sqrt(sq / k);
  }
  EXPECT_LT(err[1], 0.5 * err[0]) << err[0] << " → " << err[1];
  EXPECT_LT(err[1], 0.3);
}

TEST(MapMatcher, RefusesATemplateTheReliefHidesFromTheCamera) {
  // Level ground with one steep hill 110 m high beside the line of sight of a camera looking
  // 53° forward from 200 m south and 150 m up: part of the ground east of the target is behind it.
  const auto grid = GridOf(101, [](int r, int c) {
    const double x = 500.0 - 10.0 * r, y = -500.0 + 10.0 * c;
    const double d2 = (x + 60.0) * (x + 60.0) + (y - 28.0) * (y - 28.0);
    return 110.0 * std::exp(-d2 / 450.0);
  });
  Scene& s = TheScene();
  const ReliefWorld world(grid);
  const GroundRenderer& renderer = *world.renderer;
  const auto& map = world.map;
  TruthSample truth;
  truth.p_NB = Vector3d(-200.0, 0.0, -150.0);
  const double pitch = std::atan2(200.0, 150.0);  // nose up: the body-down camera looks forward
  Matrix3d R_NB;
  R_NB << std::cos(pitch), 0.0, std::sin(pitch), 0.0, 1.0, 0.0, -std::sin(pitch), 0.0,
      std::cos(pitch);
  truth.q_BN = Eigen::Quaterniond(Matrix3d(R_NB.transpose()));
  BodyPose pose{R_NB.transpose(), truth.p_NB};
  const cv::Mat image = renderer.RenderSensor(0, {pose});
  const EstimateSample prior =
      PriorOff(truth, Vector3d(2.0, -1.0, 0.0), Vector3d::Zero(), 3.0, 0.002);
  MapMatcherOptions o;
  o.max_occluded = 0.0;
  const MapMatch strict = MapMatcher(o, Camera(s.co), map).Match(image, 0, prior);
  EXPECT_EQ(strict.refusal, MapRefusal::kOccluded) << ToString(strict.refusal);
  o.max_occluded = 1.0;  // no check: whatever it decides, not for occlusion
  const MapMatch unchecked = MapMatcher(o, Camera(s.co), map).Match(image, 0, prior);
  EXPECT_NE(unchecked.refusal, MapRefusal::kOccluded);
  // Without the hill nothing is hidden.
  const ReliefWorld flat(nullptr);
  o.max_occluded = 0.0;
  const MapMatch level =
      MapMatcher(o, Camera(s.co), flat.map).Match(flat.renderer->RenderSensor(0, {pose}), 0, prior);
  EXPECT_NE(level.refusal, MapRefusal::kOccluded);
}

TEST(MapMatcher, MatchesADegradedMapWithinItsCovariance) {
  Scene& s = TheScene();
  MapDegradationOptions d;  // the defaults: coarser, blurred, another radiometry, changes
  auto map = std::make_shared<TextureMap>(s.texture, &s.renderer->world(), &d);
  const MapMatcher matcher(MapMatcherOptions{}, Camera(s.co), map);
  const TruthSample truth = TruePose();
  const EstimateSample prior =
      PriorOff(truth, Vector3d(-12.0, 4.0, 0.0), Vector3d(0.0, 0.002, -0.004), 10.0, 0.005);
  const MapMatch m = matcher.Match(ImageAt(truth), 0, prior);
  ASSERT_TRUE(m.accepted()) << ToString(m.refusal) << " peak " << m.peak;
  const Vector2d e = FixError(m.fix, truth);
  EXPECT_LT(e.norm(), 3.0);
  EXPECT_LT(e.dot(m.fix.R_xy.ldlt().solve(e)), 13.8);  // χ²(2) 0.999
}

// A map with a hole or a flat region.
class HoleMap : public MapSource {
 public:
  explicit HoleMap(float value, double height = 0.0) : value_(value), height_(height) {}
  cv::Mat Patch(const Eigen::Vector2d&, int rows, int cols, double) const override {
    return cv::Mat(rows, cols, CV_32F, cv::Scalar(value_));
  }
  double GroundHeight(double, double) const override { return height_; }
  double ground_height_sigma_m() const override { return 0.0; }
  double m_per_px() const override { return 1.0; }
  std::string description() const override { return "hole"; }

 private:
  float value_;
  double height_;
};

TEST(MapMatcher, RefusesWhatItCannotMatch) {
  Scene& s = TheScene();
  const TruthSample truth = TruePose();
  const EstimateSample prior = PriorOff(truth, Vector3d::Zero(), Vector3d::Zero(), 5.0, 0.005);
  const cv::Mat image = ImageAt(truth);
  // No map data there (outside the map, no-data cells).
  const MapMatcher off(MapMatcherOptions{}, Camera(s.co),
                       std::make_shared<HoleMap>(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_EQ(off.Match(image, 0, prior).refusal, MapRefusal::kOffMap);
  // NaN elevation cells under the aircraft.
  const MapMatcher no_height(
      MapMatcherOptions{}, Camera(s.co),
      std::make_shared<HoleMap>(128.0f, std::numeric_limits<double>::quiet_NaN()));
  EXPECT_EQ(no_height.Match(image, 0, prior).refusal, MapRefusal::kNoGround);
  // A blank (cloud-covered) map region.
  const MapMatcher blank(MapMatcherOptions{}, Camera(s.co), std::make_shared<HoleMap>(128.0f));
  EXPECT_EQ(blank.Match(image, 0, prior).refusal, MapRefusal::kBlankMap);
  // A blank image (cloud under the aircraft).
  auto map = std::make_shared<TextureMap>(s.texture, &s.renderer->world(), nullptr);
  const MapMatcher matcher(MapMatcherOptions{}, Camera(s.co), map);
  EXPECT_EQ(matcher.Match(cv::Mat(480, 640, CV_8U, cv::Scalar(200)), 0, prior).refusal,
            MapRefusal::kBlankImage);
  // A prior that is not a number (a filter gone wrong upstream).
  EstimateSample nan_prior = prior;
  nan_prior.P_p(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(matcher.Match(image, 0, nan_prior).refusal, MapRefusal::kBadPrior);
  // The wrong size.
  EXPECT_EQ(matcher.Match(cv::Mat(10, 10, CV_8U, cv::Scalar(0)), 0, prior).refusal,
            MapRefusal::kBadImage);
  // The truth outside a search area its prior claims too tightly: no fix near the prior is right,
  // and none is offered.
  const EstimateSample tight =
      PriorOff(truth, Vector3d(60.0, 0.0, 0.0), Vector3d::Zero(), 1.0, 1e-4);
  const MapMatch m = matcher.Match(image, 0, tight);
  EXPECT_FALSE(m.accepted()) << "offered a fix " << FixError(m.fix, truth).transpose();
}

TEST(TextureMap, DegradedMapIsTheSameWhicheverPatchAsks) {
  Scene& s = TheScene();
  MapDegradationOptions d;
  const TextureMap map(s.texture, &s.renderer->world(), &d);
  const cv::Mat a = map.Patch(Vector2d(0.0, 0.0), 41, 41, 1.0);
  const cv::Mat b = map.Patch(Vector2d(10.0, -5.0), 41, 41, 1.0);
  // Texel (20 - 10, 20 - 5) of a (x = 10, y = -5) is texel (20, 20) of b.
  EXPECT_NEAR(a.at<float>(10, 15), b.at<float>(20, 20), 1e-3);
  const TextureMap same(s.texture, &s.renderer->world(), nullptr);
  const cv::Mat c = same.Patch(Vector2d(0.0, 0.0), 41, 41, 1.0);
  EXPECT_GT(cv::norm(a - c, cv::NORM_L1) / (41 * 41), 5.0);  // the degradation shows
}

}  // namespace
}  // namespace vigil
