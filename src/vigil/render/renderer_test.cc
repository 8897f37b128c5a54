#include "vigil/render/renderer.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/render/render_test_util.h"

namespace vigil {
namespace {

using render_test::Contains;
using render_test::Exists;
using render_test::MessageOf;
using render_test::SharedData;

constexpr float kBackground = 60.0f;
constexpr double kDotTexelM = 0.5;

// A 512×512 texture (0.5 m texels) of constant grey with one Gaussian dot (σ = 2 texels = 1 m)
// centred on texel (col 300, row 200), i.e. on the ground point returned by DotPoint().
std::shared_ptr<const GroundTexture> DotTexture() {
  cv::Mat t(512, 512, CV_32F, cv::Scalar(kBackground));
  for (int r = 180; r <= 220; ++r) {
    for (int c = 280; c <= 320; ++c) {
      const double d2 = (r - 200.0) * (r - 200.0) + (c - 300.0) * (c - 300.0);
      t.at<float>(r, c) += static_cast<float>(180.0 * std::exp(-0.5 * d2 / 4.0));
    }
  }
  return std::make_shared<GroundTexture>(t, kDotTexelM, "dot");
}

Eigen::Vector3d DotPoint() {
  return Eigen::Vector3d(-(200.0 - 255.5) * kDotTexelM, (300.0 - 255.5) * kDotTexelM, 0.0);
}

// R_BN of a body with yaw ψ, pitch θ, roll φ (R_NB = Rz(ψ) Ry(θ) Rx(φ)).
Eigen::Matrix3d AttitudeBN(double yaw_deg, double pitch_deg, double roll_deg) {
  const double k = kDegToRad;
  const Eigen::Matrix3d R_NB = (Eigen::AngleAxisd(yaw_deg * k, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(pitch_deg * k, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(roll_deg * k, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  return R_NB.transpose();
}

CameraOptions Radtan() {
  CameraOptions c;
  c.distortion = "radial-tangential";
  c.k1 = -0.28;
  c.k2 = 0.07;
  c.p1 = 2e-4;
  c.p2 = 2e-5;
  return c;
}

CameraOptions Equidistant() {
  CameraOptions c;
  c.distortion = "equidistant";
  c.k1 = -0.01;
  c.k2 = 0.002;
  return c;
}

RenderOptions Procedural() {
  RenderOptions o;
  o.texture.texture = TextureSource::kProcedural;
  return o;
}

// Intensity-weighted centroid of the dot (weights = excess over the background) in a window.
Eigen::Vector2d DotCentroid(const cv::Mat& image, const Eigen::Vector2d& around, int half) {
  double sw = 0.0, su = 0.0, sv = 0.0;
  const int u0 = static_cast<int>(std::lround(around.x()));
  const int v0 = static_cast<int>(std::lround(around.y()));
  for (int v = v0 - half; v <= v0 + half; ++v) {
    for (int u = u0 - half; u <= u0 + half; ++u) {
      if (u < 0 || v < 0 || u >= image.cols || v >= image.rows) continue;
      const double w =
          std::max(0.0, image.at<unsigned char>(v, u) - static_cast<double>(kBackground));
      sw += w;
      su += w * u;
      sv += w * v;
    }
  }
  EXPECT_GT(sw, 100.0) << "no dot near " << around.transpose();
  return Eigen::Vector2d(su / sw, sv / sw);
}

struct GeometryCase {
  const char* name;
  CameraOptions camera;
  Eigen::Matrix3d R_BN;
  Eigen::Vector3d p_NB;
};

// A body pose with attitude R_BN from which the ground point p_NF is seen at pixel uv at depth
// z_C: the camera centre is p_NF - R_NC p_CF with p_CF = z_C·Unproject(uv).
GeometryCase Case(const char* name, const CameraOptions& options, const Eigen::Matrix3d& R_BN,
                  const Eigen::Vector2d& uv, double depth_m) {
  const Camera camera(options);
  const Eigen::Vector3d p_CF = depth_m * camera.Unproject(uv);
  const Eigen::Matrix3d R_NC = CameraAttitude(camera, R_BN).transpose();
  const Eigen::Vector3d c_N = DotPoint() - R_NC * p_CF;
  return {name, options, R_BN, c_N - R_BN.transpose() * camera.p_BC()};
}

std::vector<GeometryCase> GeometryCases() {
  CameraOptions offset_camera;  // camera displaced and rotated in the body
  offset_camera.phi_CB = Eigen::Vector3d(0.05, -0.03, 0.2);
  offset_camera.p_BC = Eigen::Vector3d(0.3, -0.1, 0.2);
  return {
      Case("nadir", CameraOptions{}, AttitudeBN(0, 0, 0), {366.3, 312.8}, 150.0),
      Case("tilted", CameraOptions{}, AttitudeBN(30, 8, -12), {120.6, 80.2}, 160.0),
      Case("nadir radtan", Radtan(), AttitudeBN(-45, 2, 0), {40.4, 450.1}, 150.0),
      Case("tilted radtan", Radtan(), AttitudeBN(135, -10, 15), {600.7, 30.3}, 170.0),
      Case("tilted equidistant", Equidistant(), AttitudeBN(200, 5, 20), {500.2, 400.9}, 140.0),
      Case("offset camera", offset_camera, AttitudeBN(60, 3, 4), {250.5, 130.5}, 100.0),
  };
}

TEST(GroundRenderer, GroundPointImagesAtItsProjectedPixel) {
  for (const GeometryCase& g : GeometryCases()) {
    const Camera camera(g.camera);
    const GroundRenderer renderer(RenderOptions{}, camera, DotTexture());
    const std::optional<Eigen::Vector2d> uv =
        camera.Project(CameraFramePoint(camera, g.R_BN, g.p_NB, DotPoint()));
    ASSERT_TRUE(uv.has_value()) << g.name;
    ASSERT_TRUE(camera.InImage(*uv, 15.0)) << g.name << ": dot at " << uv->transpose();
    const cv::Mat image = renderer.Render(g.R_BN, g.p_NB);
    ASSERT_EQ(image.cols, camera.options().width);
    ASSERT_EQ(image.rows, camera.options().height);
    ASSERT_EQ(image.type(), CV_8UC1);
    const Eigen::Vector2d centroid = DotCentroid(image, *uv, 10);
    EXPECT_LT((centroid - *uv).norm(), 0.5)
        << g.name << ": centroid " << centroid.transpose() << " projected " << uv->transpose();
  }
}

TEST(GroundRenderer, RayCastHitProjectsBackToItsPixel) {
  for (const GeometryCase& g : GeometryCases()) {
    const Camera camera(g.camera);
    const GroundRenderer renderer(Procedural(), camera);
    for (const Eigen::Vector2d& uv :
         {Eigen::Vector2d(0, 0), Eigen::Vector2d(639, 479), Eigen::Vector2d(319.5, 239.5),
          Eigen::Vector2d(100.25, 400.75), Eigen::Vector2d(600, 20)}) {
      const std::optional<RayHit> hit = renderer.RayCast(g.R_BN, g.p_NB, uv);
      ASSERT_TRUE(hit.has_value()) << g.name << " " << uv.transpose();
      EXPECT_EQ(hit->p_N.z(), 0.0);
      const std::optional<Eigen::Vector2d> back =
          camera.Project(CameraFramePoint(camera, g.R_BN, g.p_NB, hit->p_N));
      ASSERT_TRUE(back.has_value());
      EXPECT_LT((*back - uv).norm(), 1e-6) << g.name << " " << uv.transpose();
    }
  }
}

TEST(GroundRenderer, RaysAboveTheHorizonSeeTheSkyConstant) {
  RenderOptions o = Procedural();
  o.sky_intensity = 222.0;
  const GroundRenderer renderer(o, Camera(CameraOptions{}));
  const Eigen::Vector3d p(0.0, 0.0, -150.0);
  // Optical axis straight up: everything is sky.
  const cv::Mat up = renderer.Render(AttitudeBN(0, 180, 0), p);
  double lo, hi;
  cv::minMaxLoc(up, &lo, &hi);
  EXPECT_EQ(lo, 222.0);
  EXPECT_EQ(hi, 222.0);
  // Optical axis to the north, horizontal: image x points up, so the right half is sky.
  const Eigen::Matrix3d R_BN = AttitudeBN(0, 90, 0);
  const cv::Mat side = renderer.Render(R_BN, p);
  EXPECT_EQ(side.at<unsigned char>(240, 630), 222);
  EXPECT_FALSE(renderer.RayCast(R_BN, p, Eigen::Vector2d(630, 240)).has_value());
  const std::optional<RayHit> ground = renderer.RayCast(R_BN, p, Eigen::Vector2d(10, 240));
  ASSERT_TRUE(ground.has_value());
  EXPECT_NEAR(ground->p_N.x(), 150.0 / ((319.5 - 10.0) / 400.0), 1e-6);
}

TEST(GroundRenderer, SameSeedGivesIdenticalImages) {
  RenderOptions o = Procedural();
  o.world = RenderWorld::kCity;
  o.sensor_noise_sigma = 3.0;
  o.exposure_gain_min = 0.7;
  o.exposure_gain_max = 1.3;
  o.motion_blur = true;
  o.motion_blur_samples = 3;
  o.seed = 99;
  const Camera camera(CameraOptions{});
  const GroundRenderer a(o, camera);
  const GroundRenderer b(o, camera);
  const std::vector<BodyPose> poses = {{AttitudeBN(-45, 2, 0), Eigen::Vector3d(10, 20, -150)},
                                       {AttitudeBN(-45, 2, 0), Eigen::Vector3d(10.1, 19.9, -150)}};
  const cv::Mat ia = a.RenderSensor(1'250'000'000, poses);
  const cv::Mat ib = b.RenderSensor(1'250'000'000, poses);
  EXPECT_EQ(cv::norm(ia, ib, cv::NORM_INF), 0.0);
  o.seed = 100;
  const GroundRenderer c(o, camera);
  EXPECT_GT(cv::norm(ia, c.RenderSensor(1'250'000'000, poses), cv::NORM_L1), 0.0);
  // Another frame time draws other noise.
  EXPECT_GT(cv::norm(ia, a.RenderSensor(1'300'000'000, poses), cv::NORM_L1), 0.0);
}

TEST(GroundRenderer, SensorNoiseHasTheConfiguredSigma) {
  RenderOptions o = Procedural();
  o.sensor_noise_sigma = 4.0;
  const GroundRenderer renderer(o, Camera(CameraOptions{}));
  const BodyPose pose{AttitudeBN(10, 0, 0), Eigen::Vector3d(0, 0, -150)};
  const cv::Mat ideal = renderer.Render(pose.R_BN, pose.p_NB);
  const cv::Mat noisy = renderer.RenderSensor(0, {pose});
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (int v = 0; v < ideal.rows; ++v) {
    for (int u = 0; u < ideal.cols; ++u) {
      const int i = ideal.at<unsigned char>(v, u);
      if (i < 20 || i > 235) continue;  // away from saturation
      const double d = noisy.at<unsigned char>(v, u) - i;
      sum += d;
      sum2 += d * d;
      ++n;
    }
  }
  ASSERT_GT(n, 100000);
  const double mean = sum / n;
  const double sigma = std::sqrt(sum2 / n - mean * mean);
  // Rounding both images adds about 1/12 grey level² of variance; the sample σ of ~3e5 pixels is
  // within ±1 % (4 standard errors).
  EXPECT_NEAR(mean, 0.0, 0.05);
  EXPECT_NEAR(sigma, std::sqrt(16.0 + 1.0 / 6.0), 0.05 * 4.0);
}

TEST(GroundRenderer, ExposureGainSwingsBetweenItsBounds) {
  RenderOptions o = Procedural();
  o.exposure_gain_min = 0.5;
  o.exposure_gain_max = 1.5;
  o.exposure_period_s = 20.0;
  const GroundRenderer renderer(o, Camera(CameraOptions{}));
  EXPECT_DOUBLE_EQ(renderer.Gain(0), 0.5);
  EXPECT_DOUBLE_EQ(renderer.Gain(10 * kNsPerSecond), 1.5);
  EXPECT_NEAR(renderer.Gain(5 * kNsPerSecond), 1.0, 1e-12);
  const BodyPose pose{AttitudeBN(0, 0, 0), Eigen::Vector3d(5, 5, -150)};
  const cv::Mat ideal = renderer.Render(pose.R_BN, pose.p_NB);
  cv::Mat ideal_f, dark_f;
  ideal.convertTo(ideal_f, CV_32F);
  renderer.RenderSensor(0, {pose}).convertTo(dark_f, CV_32F);
  EXPECT_LE(cv::norm(dark_f, 0.5 * ideal_f, cv::NORM_INF), 1.0);
}

TEST(GroundRenderer, MotionBlurSmearsAlongTheMotionOnly) {
  RenderOptions o = Procedural();
  o.motion_blur = true;
  o.exposure_time_s = 0.1;
  o.motion_blur_samples = 9;
  const Camera camera(CameraOptions{});
  const GroundRenderer renderer(o, camera);
  EXPECT_EQ(renderer.ExposureOffsets().size(), 9u);
  EXPECT_EQ(renderer.ExposureOffsets().front(), -50'000'000);
  EXPECT_EQ(renderer.ExposureOffsets().back(), 50'000'000);
  // Flying north at 25 m/s: 2.5 m (6.7 px along image x) during the exposure.
  std::vector<BodyPose> poses;
  for (const TimeNs dt : renderer.ExposureOffsets()) {
    poses.push_back({Eigen::Matrix3d::Identity(), Eigen::Vector3d(25.0 * ToSeconds(dt), 0, -150)});
  }
  const cv::Mat blurred = renderer.RenderSensor(0, poses);
  const cv::Mat sharp = renderer.RenderSensor(0, {poses[4]});
  auto gradient_energy = [](const cv::Mat& image, int dx, int dy) {
    cv::Mat g;
    cv::Sobel(image, g, CV_32F, dx, dy);
    return cv::norm(g, cv::NORM_L2SQR);
  };
  const double ratio_x = gradient_energy(blurred, 1, 0) / gradient_energy(sharp, 1, 0);
  const double ratio_y = gradient_energy(blurred, 0, 1) / gradient_energy(sharp, 0, 1);
  EXPECT_LT(ratio_x, 0.5);
  EXPECT_GT(ratio_y, 1.5 * ratio_x);
}

TEST(GroundRenderer, RenderedGroundHasTrackableCorners) {
  std::vector<std::pair<std::string, RenderOptions>> cases = {{"procedural", Procedural()}};
  const std::string pix4d = SharedData(std::string("textures/") + kPix4dTextureFile);
  RenderOptions real;
  real.texture.texture = TextureSource::kPix4d;
  real.texture.texture_dir = SharedData("textures");
  if (Exists(pix4d)) cases.emplace_back("pix4d", real);
  RenderOptions city = Procedural();
  city.world = RenderWorld::kCity;
  cases.emplace_back("city", city);
  for (const auto& [name, options] : cases) {
    const GroundRenderer renderer(options, Camera(CameraOptions{}));
    const cv::Mat image =
        renderer.Render(AttitudeBN(-45, 2, 0), Eigen::Vector3d(-300.0, 250.0, -150.0));
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(image, corners, 400, 0.01, 10.0);
    EXPECT_GE(corners.size(), 150u) << name;
  }
  if (!Exists(pix4d)) GTEST_SKIP() << "pix4d case skipped, shared data absent: " << pix4d;
}

TEST(GroundRenderer, AutoTextureWorksWithoutTheSharedData) {
  RenderOptions o;
  o.texture.texture_dir = "/nonexistent/vigil/textures";
  const GroundRenderer renderer(o, Camera(CameraOptions{}));
  EXPECT_TRUE(Contains(renderer.texture().source(), "procedural"));
  const cv::Mat image = renderer.Render(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -150));
  cv::Scalar mean, stddev;
  cv::meanStdDev(image, mean, stddev);
  EXPECT_GT(stddev[0], 10.0);
  o.texture.texture = TextureSource::kPix4d;
  EXPECT_TRUE(Contains(MessageOf([&] { GroundRenderer(o, Camera(CameraOptions{})); }),
                       std::string("/nonexistent/vigil/textures/") + kPix4dTextureFile));
}

TEST(GroundRenderer, OptionsValidationNamesTheField) {
  const Camera camera(CameraOptions{});
  RenderOptions o = Procedural();
  o = Procedural();
  o.exposure_gain_max = 0.5;
  EXPECT_TRUE(Contains(MessageOf([&] { o.Validate("render"); }), "render.exposure_gain_max"));
  o = Procedural();
  o.city.block_m = 110.0;
  EXPECT_TRUE(Contains(MessageOf([&] { o.Validate("render"); }), "render.city.block_m"));
  o = Procedural();
  o.sensor_noise_sigma = -1.0;
  EXPECT_TRUE(Contains(MessageOf([&] { o.Validate("render"); }), "render.sensor_noise_sigma"));
  o = Procedural();
  o.terrain.relief_m = -2.0;
  EXPECT_TRUE(Contains(MessageOf([&] { o.Validate("render"); }), "render.terrain.relief_m"));
}

// ---- City and terrain -------------------------------------------------------------------------

std::optional<Building> SomeBuilding(const World& world) {
  for (std::int64_t i = 0; i < 20; ++i) {
    for (std::int64_t j = 0; j < 20; ++j) {
      if (auto b = world.LotBuilding(i, j)) return b;
    }
  }
  return std::nullopt;
}

TEST(CityWorld, PixelLookingAtARoofHasTheRoofsRange) {
  RenderOptions o = Procedural();
  o.world = RenderWorld::kCity;
  const Camera camera(CameraOptions{});
  const GroundRenderer renderer(o, camera);
  const std::optional<Building> b = SomeBuilding(renderer.world());
  ASSERT_TRUE(b.has_value());
  EXPECT_GE(b->height_m, o.city.height_min_m);
  EXPECT_LE(b->height_m, o.city.height_max_m);
  EXPECT_DOUBLE_EQ(b->z_roof, -b->height_m);  // flat ground
  // Nadir camera 150 m above the ground over a point of the roof (not its centre).
  const Eigen::Vector3d over(0.3 * b->x0 + 0.7 * b->x1, 0.6 * b->y0 + 0.4 * b->y1, -150.0);
  const Eigen::Matrix3d R_BN = AttitudeBN(-45, 0, 0);
  const std::optional<RayHit> hit = renderer.RayCast(R_BN, over, Eigen::Vector2d(319.5, 239.5));
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->surface, Surface::kRoof);
  EXPECT_NEAR((hit->p_N - over).norm(), 150.0 - b->height_m, 1e-9);
  EXPECT_NEAR(hit->p_N.x(), over.x(), 1e-9);
  EXPECT_NEAR(hit->p_N.y(), over.y(), 1e-9);
  // An oblique pixel: its hit still projects back to the pixel, and nothing lies in front of it.
  const Eigen::Vector2d uv(40.0, 420.0);
  const std::optional<RayHit> oblique = renderer.RayCast(AttitudeBN(-45, 25, 20), over, uv);
  ASSERT_TRUE(oblique.has_value());
  const std::optional<Eigen::Vector2d> back =
      camera.Project(CameraFramePoint(camera, AttitudeBN(-45, 25, 20), over, oblique->p_N));
  ASSERT_TRUE(back.has_value());
  EXPECT_LT((*back - uv).norm(), 1e-6);
}

TEST(CityWorld, HorizontalRayMeetsTheWallAndStreetsAreFree) {
  const World world(RenderWorld::kCity, TerrainOptions{}, CityOptions{});
  const std::optional<Building> b = SomeBuilding(world);
  ASSERT_TRUE(b.has_value());
  const double y = 0.5 * (b->y0 + b->y1);
  const double z = b->z_roof + 1.0;            // 1 m below the roof
  const Eigen::Vector3d c(b->x0 - 0.3, y, z);  // 0.3 m in front of the south wall (inside the lot)
  const std::optional<RayHit> hit = world.Intersect(c, Eigen::Vector3d(2.0, 0.0, 0.0), 1e4);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->surface, Surface::kWall);
  EXPECT_NEAR(hit->t, 0.15, 1e-12);
  EXPECT_NEAR(hit->n_N.x(), -1.0, 1e-12);
  // Looking straight down onto the crossing of two streets: the street surface at z = 0.
  const std::optional<RayHit> street =
      world.Intersect(Eigen::Vector3d(0.0, 0.0, -150.0), Eigen::Vector3d::UnitZ(), 1e4);
  ASSERT_TRUE(street.has_value());
  EXPECT_EQ(street->surface, Surface::kStreet);
  EXPECT_NEAR(street->t, 150.0, 1e-12);
  EXPECT_TRUE(world.OnStreet(0.0, 0.0));
  // Buildings never stand on streets.
  for (std::int64_t i = -8; i < 8; ++i) {
    for (std::int64_t j = -8; j < 8; ++j) {
      if (const auto lot = world.LotBuilding(i, j)) {
        for (const double fx : {0.0, 0.5, 1.0}) {
          for (const double fy : {0.0, 0.5, 1.0}) {
            EXPECT_FALSE(world.OnStreet(lot->x0 + fx * (lot->x1 - lot->x0),
                                        lot->y0 + fy * (lot->y1 - lot->y0)));
          }
        }
      }
    }
  }
}

TEST(CityWorld, CityIsSeededAndBuildingsVary) {
  CityOptions a;
  const World w1(RenderWorld::kCity, TerrainOptions{}, a);
  const World w2(RenderWorld::kCity, TerrainOptions{}, a);
  a.seed = 4;
  const World w3(RenderWorld::kCity, TerrainOptions{}, a);
  int same = 0, differ = 0, built = 0;
  double lo = 1e9, hi = 0.0;
  for (std::int64_t i = -10; i < 10; ++i) {
    for (std::int64_t j = -10; j < 10; ++j) {
      const auto b1 = w1.LotBuilding(i, j);
      const auto b2 = w2.LotBuilding(i, j);
      const auto b3 = w3.LotBuilding(i, j);
      ASSERT_EQ(b1.has_value(), b2.has_value());
      if (b1) {
        ++built;
        EXPECT_EQ(b1->height_m, b2->height_m);
        lo = std::min(lo, b1->height_m);
        hi = std::max(hi, b1->height_m);
        if (b3 && b3->height_m == b1->height_m) {
          ++same;
        } else {
          ++differ;
        }
      }
    }
  }
  EXPECT_GT(built, 250);  // 400 lots, 15 % empty
  EXPECT_GT(differ, 200);
  EXPECT_LT(same, differ / 10);
  EXPECT_LT(lo, 10.0);
  EXPECT_GT(hi, 35.0);
}

TEST(TerrainWorld, RayCastLandsOnTheReliefWithNothingInFront) {
  RenderOptions o = Procedural();
  o.terrain.relief_m = 10.0;
  const Camera camera(CameraOptions{});
  const GroundRenderer renderer(o, camera);
  const World& world = renderer.world();
  double lo = 1e9, hi = -1e9;
  for (int k = 0; k < 2000; ++k) {
    const double h = world.GroundHeight(13.7 * k - 5000.0, 7.1 * (k % 97) - 300.0);
    lo = std::min(lo, h);
    hi = std::max(hi, h);
  }
  EXPECT_GE(lo, -10.0);
  EXPECT_LE(hi, 10.0);
  EXPECT_GT(hi - lo, 8.0);
  const Eigen::Matrix3d R_BN = AttitudeBN(-45, 20, 15);
  const Eigen::Vector3d p(100.0, -50.0, -150.0);
  const Eigen::Vector3d c = CameraCentre(camera, R_BN, p);
  for (const Eigen::Vector2d& uv : {Eigen::Vector2d(0, 0), Eigen::Vector2d(639, 479),
                                    Eigen::Vector2d(320, 240), Eigen::Vector2d(50, 430)}) {
    const std::optional<RayHit> hit = renderer.RayCast(R_BN, p, uv);
    ASSERT_TRUE(hit.has_value());
    EXPECT_NEAR(hit->p_N.z(), -world.GroundHeight(hit->p_N.x(), hit->p_N.y()), 1e-3);
    for (int s = 1; s < 200; ++s) {  // every point of the ray before the hit is above ground
      const Eigen::Vector3d q = c + (s / 200.0) * (hit->p_N - c);
      ASSERT_LT(q.z(), -world.GroundHeight(q.x(), q.y())) << uv.transpose() << " step " << s;
    }
  }
}

/// Steep seeded relief on a 10 m grid (slopes up to about 2), 1 km square.
std::shared_ptr<const HeightGrid> SteepGrid() {
  const int n = 101;
  std::vector<float> h(static_cast<std::size_t>(n * n));
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      h[static_cast<std::size_t>(r * n + c)] =
          static_cast<float>(60.0 * std::sin(0.21 * r + 0.4) * std::cos(0.13 * c) +
                             15.0 * std::sin(1.9 * r + 2.3 * c));
    }
  }
  return std::make_shared<const HeightGrid>(n, n, 10.0, 500.0, -500.0, std::move(h), "steep");
}

TEST(TerrainWorld, ElevationModelRaysLandOnItWithNothingInFrontAndItsNormal) {
  RenderOptions o = Procedural();
  o.terrain.grid = SteepGrid();
  const Camera camera(CameraOptions{});
  const GroundRenderer renderer(o, camera);
  const World& world = renderer.world();
  EXPECT_FALSE(world.flat());
  EXPECT_EQ(world.GroundHeight(123.0, -77.0), o.terrain.grid->Height(123.0, -77.0));
  // Oblique views from above the highest ground and from a valley below it, inside the grid
  // and over its mirror image.
  const std::array<std::pair<Eigen::Matrix3d, Eigen::Vector3d>, 3> views = {{
      {AttitudeBN(-45, 20, 15), Eigen::Vector3d(100.0, -50.0, -250.0)},
      {AttitudeBN(30, -35, 0),
       Eigen::Vector3d(-300.0, 200.0, -(world.GroundHeight(-300, 200) + 40))},
      {AttitudeBN(100, 10, -25), Eigen::Vector3d(1400.0, 900.0, -200.0)},
  }};
  int hits = 0;
  for (const auto& [R_BN, p] : views) {
    const Eigen::Vector3d c = CameraCentre(camera, R_BN, p);
    for (int v = 0; v < 480; v += 37) {
      for (int u = 0; u < 640; u += 41) {
        const std::optional<RayHit> hit = renderer.RayCast(R_BN, p, Eigen::Vector2d(u, v));
        if (!hit) continue;
        ++hits;
        EXPECT_NEAR(hit->p_N.z(), -world.GroundHeight(hit->p_N.x(), hit->p_N.y()), 1e-6);
        for (int s = 1; s < 400; ++s) {  // every point of the ray before the hit is above ground
          const Eigen::Vector3d q = c + (s / 400.0) * (hit->p_N - c);
          ASSERT_LT(q.z(), -world.GroundHeight(q.x(), q.y()) + 1e-9)
              << u << " " << v << " step " << s;
        }
        // The normal is the surface's: perpendicular to a small step along the ground.
        const double e = 0.01;
        const Eigen::Vector3d a(hit->p_N.x() + e, hit->p_N.y(),
                                -world.GroundHeight(hit->p_N.x() + e, hit->p_N.y()));
        const Eigen::Vector3d b(hit->p_N.x(), hit->p_N.y() + e,
                                -world.GroundHeight(hit->p_N.x(), hit->p_N.y() + e));
        EXPECT_LT(std::abs(hit->n_N.dot((a - hit->p_N).normalized())), 0.05);
        EXPECT_LT(std::abs(hit->n_N.dot((b - hit->p_N).normalized())), 0.05);
        EXPECT_LT(hit->n_N.z(), 0.0);  // up
      }
    }
  }
  EXPECT_GT(hits, 300);
  // A ray climbing from above all ground sees the sky.
  EXPECT_FALSE(world.Intersect(Eigen::Vector3d(0, 0, -500), Eigen::Vector3d(1, 0, -0.1), 1e6));
}

}  // namespace
}  // namespace vigil
