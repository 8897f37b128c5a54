#include "vigil/frontend/klt_tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <set>

#include "vigil/core/error.h"
#include "vigil/core/units.h"
#include "vigil/frontend/test_scene.h"

namespace vigil {
namespace {

using test::CameraPose;
using test::GroundScene;
using test::NadirAttitude;

constexpr TimeNs kFramePeriodNs = 50'000'000;  // 20 Hz
constexpr double kHeight_m = 150.0;
// 3 px per frame at f = 400 px and 150 m (scenarios.md §1 flies 25 m/s at 20 Hz: 3.3 px/frame).
constexpr double kStep_m = 3.0 * kHeight_m / 400.0;

const cv::Mat& Texture() {
  static const cv::Mat tex = test::BlobTexture(2400, 1800, 7);
  return tex;
}

GroundScene DefaultScene() { return GroundScene(Texture(), 0.25, Camera(CameraOptions{})); }

/// Forward flight along x_N with a slow yaw drift and a small roll oscillation.
CameraPose FlightPose(int k) {
  CameraPose pose;
  pose.c_N = Eigen::Vector3d(kStep_m * k, 0.2 * k, -kHeight_m);
  pose.R_CN = NadirAttitude(0.004 * k, 0.01 * std::sin(0.2 * k), 0.015 * std::sin(0.3 * k));
  return pose;
}

Eigen::Matrix3d RotationPrior(const CameraPose& from, const CameraPose& to) {
  return to.R_CN * from.R_CN.transpose();  // R_C1C0 = R_C1N R_C0Nᵀ
}

std::map<std::uint64_t, Eigen::Vector2d> ById(const CameraFrame& frame) {
  std::map<std::uint64_t, Eigen::Vector2d> m;
  for (const FeatureObservation& f : frame.features) m[f.id] = f.uv;
  return m;
}

TEST(FrontEndOptions, ValidateNamesTheField) {
  FrontEndOptions o;
  EXPECT_NO_THROW(o.Validate("frontend"));
  auto message = [](FrontEndOptions bad) {
    try {
      bad.Validate("frontend");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  FrontEndOptions b = o;
  b.grid_rows = 0;
  EXPECT_NE(message(b).find("frontend.grid_rows"), std::string::npos) << message(b);
  b = o;
  b.window_size_px = 20;
  EXPECT_NE(message(b).find("frontend.window_size_px"), std::string::npos) << message(b);
  b = o;
  b.ransac_confidence = 1.0;
  EXPECT_NE(message(b).find("frontend.ransac_confidence"), std::string::npos) << message(b);
  b = o;
  b.redetect_fraction = 0.0;
  EXPECT_NE(message(b).find("frontend.redetect_fraction"), std::string::npos) << message(b);
  b = o;
  b.corrupt_max_px = 1.0;
  EXPECT_NE(message(b).find("frontend.corrupt_max_px"), std::string::npos) << message(b);
  b = o;
  b.geometric_model = GeometricModel::kFundamental;
  b.ransac_min_points = 5;
  EXPECT_NE(message(b).find("frontend.ransac_min_points"), std::string::npos) << message(b);
  EXPECT_THROW(KltFrontEnd(b, Camera(CameraOptions{})), InputError);
}

// Every feature tracked from frame k-1 to k lands within 0.2 px of where the known motion puts it.
void ExpectTracksFollowMotion(bool use_prior) {
  const GroundScene scene = DefaultScene();
  KltFrontEnd fe(FrontEndOptions{}, scene.camera());
  CameraFrame prev;
  double worst = 0.0;
  int checked = 0;
  for (int k = 0; k < 30; ++k) {
    std::optional<Eigen::Matrix3d> prior;
    if (use_prior && k > 0) prior = RotationPrior(FlightPose(k - 1), FlightPose(k));
    const CameraFrame frame = fe.Process(k * kFramePeriodNs, scene.Render(FlightPose(k)), prior);
    EXPECT_GE(frame.features.size(), 0.9 * 150) << "frame " << k;
    const auto before = ById(prev);
    for (const FeatureObservation& f : frame.features) {
      const auto it = before.find(f.id);
      if (it == before.end()) continue;
      const Eigen::Vector2d truth = scene.Transfer(it->second, FlightPose(k - 1), FlightPose(k));
      const double e = (f.uv - truth).norm();
      worst = std::max(worst, e);
      EXPECT_LT(e, 0.2) << "frame " << k << " id " << f.id << " at " << f.uv.transpose();
      ++checked;
    }
    prev = frame;
  }
  EXPECT_GT(checked, 29 * 120);
  ::testing::Test::RecordProperty("worst_step_error_px", std::to_string(worst));
  std::cout << "[ metric ] worst per-frame tracking error " << worst << " px over " << checked
            << " steps (prior " << use_prior << ")\n";
}

TEST(KltFrontEnd, TracksFollowKnownMotion) { ExpectTracksFollowMotion(false); }
TEST(KltFrontEnd, TracksFollowKnownMotionWithRotationPrior) { ExpectTracksFollowMotion(true); }

// A 4° roll step (80 °/s at 20 Hz, a brisk fixed-wing roll) moves features by ~28 px, beyond the
// reach of LK without a pyramid; the gyro prior puts LK next to the answer.
TEST(KltFrontEnd, RotationPriorTracksLargeRotation) {
  const GroundScene scene = DefaultScene();
  CameraPose p0, p1;
  p1.R_CN = NadirAttitude(0.0, 0.0, 4.0 * kDegToRad);
  p1.c_N = Eigen::Vector3d(kStep_m, 0.0, -kHeight_m);
  const cv::Mat i0 = scene.Render(p0), i1 = scene.Render(p1);
  FrontEndOptions o;
  o.pyramid_levels = 0;  // capture range ~ half a window: the prior is what makes this work
  for (bool with_prior : {true, false}) {
    KltFrontEnd fe(o, scene.camera());
    const auto before = ById(fe.Process(0, i0));
    std::optional<Eigen::Matrix3d> prior;
    if (with_prior) prior = RotationPrior(p0, p1);
    const CameraFrame f1 = fe.Process(kFramePeriodNs, i1, prior);
    int kept = 0, correct = 0;
    int visible = 0;
    for (const auto& [id, uv] : before) {
      if (scene.camera().InImage(scene.Transfer(uv, p0, p1), o.border_px)) ++visible;
    }
    for (const FeatureObservation& f : f1.features) {
      const auto it = before.find(f.id);
      if (it == before.end()) continue;
      ++kept;
      // Bound: a 4° tilt stretches the image locally by up to 2 tan(α) Δθ ≈ 8 % at the edges
      // (α = 31°), which LK's translation model over a 21 px window turns into up to ~0.4 px.
      const double e = (f.uv - scene.Transfer(it->second, p0, p1)).norm();
      correct += e < 0.5;
      if (with_prior) {
        EXPECT_LT(e, 0.5);
      }
    }
    std::cout << "[ metric ] 4° roll step, prior " << with_prior << ": " << kept << " of "
              << visible << " visible tracks kept, " << correct << " within 0.5 px\n";
    if (with_prior) {
      EXPECT_GE(correct, 0.95 * visible);
    } else {
      EXPECT_LT(correct, 0.5 * visible);  // shows the prior is doing the work
    }
  }
}

TEST(KltFrontEnd, IdsPersistAndAreNeverReused) {
  const GroundScene scene = DefaultScene();
  KltFrontEnd fe(FrontEndOptions{}, scene.camera());
  std::set<std::uint64_t> alive, retired;
  std::uint64_t max_id = 0;
  bool any = false;
  for (int k = 0; k < 60; ++k) {
    // Faster than FlightPose so that many tracks leave the image and new ones start.
    CameraPose pose = FlightPose(k);
    pose.c_N.x() *= 3.0;
    const CameraFrame frame = fe.Process(k * kFramePeriodNs, scene.Render(pose));
    std::set<std::uint64_t> now;
    for (const FeatureObservation& f : frame.features) {
      EXPECT_TRUE(now.insert(f.id).second) << "duplicate id " << f.id;
      EXPECT_FALSE(retired.count(f.id)) << "retired id " << f.id << " reused at frame " << k;
      if (!alive.count(f.id)) {
        // A new track: its id is above every id seen so far.
        if (any) {
          EXPECT_GT(f.id, max_id);
        }
      }
    }
    for (std::uint64_t id : now) {
      max_id = std::max(max_id, id);
      any = true;
    }
    for (std::uint64_t id : alive) {
      if (!now.count(id)) retired.insert(id);
    }
    alive = now;
  }
  const TrackStats& s = fe.stats();
  std::uint64_t ended = 0;
  for (std::uint64_t e : s.ended) ended += e;
  EXPECT_EQ(ended, retired.size());
  EXPECT_EQ(s.tracks_started, retired.size() + alive.size());
  EXPECT_GT(retired.size(), 100u);
  EXPECT_GT(s.Ended(TrackEnd::kBorder), 0u);
  // The histogram of finished lengths counts every retired track once.
  std::uint64_t in_histogram = 0;
  for (std::uint64_t c : s.finished_lengths) in_histogram += c;
  EXPECT_EQ(in_histogram, retired.size());
}

TEST(KltFrontEnd, ForwardBackwardRejectsInjectedBadTracks) {
  const GroundScene scene = DefaultScene();
  FrontEndOptions o;
  o.corrupt_fraction = 0.1;
  o.corrupt_stage =
      CorruptStage::kTracking;  // displaced after the forward LK, before the backward check
  o.corrupt_min_px = 3.0;
  o.corrupt_max_px = 15.0;
  KltFrontEnd fe(o, scene.camera());
  std::uint64_t corrupted = 0;
  for (int k = 0; k < 20; ++k) {
    fe.Process(k * kFramePeriodNs, scene.Render(FlightPose(k)));
    for (const CorruptedTrack& c : fe.last_report().corrupted) {
      ++corrupted;
      ASSERT_TRUE(c.ended.has_value()) << "corrupted track " << c.id << " survived";
      EXPECT_EQ(*c.ended, TrackEnd::kForwardBackward) << "track " << c.id;
    }
  }
  EXPECT_GT(corrupted, 200u);
  EXPECT_EQ(fe.stats().CorruptedEnded(TrackEnd::kForwardBackward), corrupted);
  // The clean tracks pass: apart from the injected ones, forward-backward rejects almost nothing.
  const std::uint64_t fb_clean = fe.stats().Ended(TrackEnd::kForwardBackward) - corrupted;
  EXPECT_LT(fb_clean, 0.01 * 20 * 150);
}

struct CorruptionResult {
  int corrupted = 0;  ///< displaced and still in the image
  int rejected = 0;   ///< ... of which rejected by the geometric check
  int clean_tested = 0;
  int clean_rejected = 0;
};

CorruptionResult RunCorruption(bool select_planar_model, GeometryCheck expected) {
  const GroundScene scene = DefaultScene();
  FrontEndOptions o;
  o.select_planar_model = select_planar_model;
  o.corrupt_fraction = 0.1;
  o.corrupt_stage = CorruptStage::kGeometry;  // displaced after the forward-backward check
  o.corrupt_min_px = 3.0;
  o.corrupt_max_px = 15.0;
  KltFrontEnd fe(o, scene.camera());
  CorruptionResult res;
  for (int k = 0; k < 40; ++k) {
    fe.Process(k * kFramePeriodNs, scene.Render(FlightPose(k)));
    const FrameReport& r = fe.last_report();
    if (k == 0) continue;
    EXPECT_EQ(r.geometry, expected) << "frame " << k;
    int corrupted_here = 0, corrupted_by_ransac = 0;
    for (const CorruptedTrack& c : r.corrupted) {
      if (c.ended == TrackEnd::kBorder) continue;  // pushed out of the image, not a RANSAC case
      ++corrupted_here;
      corrupted_by_ransac += c.ended == TrackEnd::kRansac;
    }
    res.corrupted += corrupted_here;
    res.rejected += corrupted_by_ransac;
    res.clean_tested += r.geometry_tested - corrupted_here;
    res.clean_rejected += r.ended[static_cast<int>(TrackEnd::kRansac)] - corrupted_by_ransac;
  }
  std::cout << "[ metric ] 10 % corrupted tracks (3-15 px), planar selection "
            << select_planar_model << ": rejected " << res.rejected << " of " << res.corrupted
            << " = " << 100.0 * res.rejected / res.corrupted << " %; clean tracks rejected "
            << res.clean_rejected << " of " << res.clean_tested << "\n";
  EXPECT_GT(res.corrupted, 300);
  EXPECT_LT(res.clean_rejected, 0.01 * res.clean_tested);
  return res;
}

// Over flat ground the homography is exact, so every displacement of 3 px or more (three times the
// threshold) is an outlier of it; the clean tracks stay.
TEST(KltFrontEnd, RansacRejectsCorruptedTracksAndKeepsInliers) {
  const CorruptionResult r = RunCorruption(true, GeometryCheck::kPlanar);
  EXPECT_EQ(r.rejected, r.corrupted);
}

// Essential matrix only: over a plane a second E (epipole at the image centre) fits the ground
// as well as the true one, and displacements along its epipolar lines pass, so fewer corrupted
// tracks are caught than with the homography (all). The clean tracks must still be kept
// (RunCorruption), and most corrupted ones still go: 74 % on this fixed scene when the bound
// was set; below half would mean the essential check has lost its power.
TEST(KltFrontEnd, EssentialOnlyRejectsMostCorruptedTracks) {
  const CorruptionResult r = RunCorruption(false, GeometryCheck::kEssential);
  const double fraction = static_cast<double>(r.rejected) / r.corrupted;
  ::testing::Test::RecordProperty("essential_only_rejected_fraction", std::to_string(fraction));
  EXPECT_GT(fraction, 0.5);
  EXPECT_LE(r.rejected, r.corrupted);
}

// A patch of another texture slides across the image against the scene's motion: it is tracked
// well (forward-backward passes) but violates the epipolar geometry of the ground.
TEST(KltFrontEnd, RansacRejectsIndependentlyMovingPatch) {
  const GroundScene scene = DefaultScene();
  const cv::Mat patch = test::BlobTexture(140, 140, 99);
  KltFrontEnd fe(FrontEndOptions{}, scene.camera());
  std::map<std::uint64_t, int> seen;  // id -> frames observed
  int detected_on_patch = 0;
  int tracked_on_patch = 0;
  for (int k = 0; k < 20; ++k) {
    cv::Mat img = scene.Render(FlightPose(k));
    const cv::Rect where(250, 100 + 6 * k, patch.cols, patch.rows);
    patch.copyTo(img(where));
    const CameraFrame frame = fe.Process(k * kFramePeriodNs, img);
    // Away from the patch edges, where LK windows would mix the patch and the ground.
    const cv::Rect2d interior(where.x + 12, where.y + 12, where.width - 24, where.height - 24);
    for (const FeatureObservation& f : frame.features) {
      const int n = ++seen[f.id];
      if (!interior.contains(cv::Point2d(f.uv.x(), f.uv.y()))) continue;
      if (n == 1) {
        ++detected_on_patch;
      } else {
        ++tracked_on_patch;
        ADD_FAILURE() << "frame " << k << ": track " << f.id << " followed the moving patch";
      }
    }
    if (k > 0) {
      EXPECT_EQ(fe.last_report().geometry, GeometryCheck::kPlanar);
    }
  }
  EXPECT_GT(detected_on_patch, 10);
  EXPECT_EQ(tracked_on_patch, 0);
  EXPECT_GE(fe.stats().Ended(TrackEnd::kRansac), static_cast<std::uint64_t>(detected_on_patch) / 2);
}

TEST(KltFrontEnd, FeaturesSpreadOverGridCells) {
  const GroundScene scene = DefaultScene();
  const FrontEndOptions o;
  KltFrontEnd fe(o, scene.camera());
  const CameraFrame frame = fe.Process(0, scene.Render(FlightPose(0)));
  const int per_cell =
      (o.max_features + o.grid_cols * o.grid_rows - 1) / (o.grid_cols * o.grid_rows);
  std::vector<int> count(static_cast<std::size_t>(o.grid_cols * o.grid_rows), 0);
  const auto cols = static_cast<std::size_t>(o.grid_cols);
  for (const FeatureObservation& f : frame.features) {
    const int cx = static_cast<int>(f.uv.x() * o.grid_cols / 640.0);
    const int cy = static_cast<int>(f.uv.y() * o.grid_rows / 480.0);
    ++count[static_cast<std::size_t>(cy) * cols + static_cast<std::size_t>(cx)];
    EXPECT_TRUE(scene.camera().InImage(f.uv, o.border_px));
  }
  EXPECT_EQ(frame.features.size(), static_cast<std::size_t>(o.max_features));
  for (std::size_t c = 0; c < count.size(); ++c) {
    EXPECT_GE(count[c], 1) << "cell " << c << " is empty";
    EXPECT_LE(count[c], per_cell) << "cell " << c;
  }
  // Minimum distance between features.
  for (std::size_t i = 0; i < frame.features.size(); ++i) {
    for (std::size_t j = i + 1; j < frame.features.size(); ++j) {
      EXPECT_GE((frame.features[i].uv - frame.features[j].uv).norm(), o.min_distance_px - 1.0);
    }
  }
}

CameraOptions EurocLikeCamera() {
  CameraOptions c;  // EuRoC cam0 (V1_01 sensor.yaml)
  c.width = 752;
  c.height = 480;
  c.fx = 458.654;
  c.fy = 457.296;
  c.cx = 367.215;
  c.cy = 248.375;
  c.distortion = "radial-tangential";
  c.k1 = -0.28340811;
  c.k2 = 0.07395907;
  c.p1 = 0.00019359;
  c.p2 = 1.76187114e-05;
  return c;
}

// With strong radial distortion the features' xn come from the camera model, and the essential
// matrix on them keeps the clean tracks; the tracks follow the true (distorted) motion.
TEST(KltFrontEnd, DistortedImagesUndistortThroughTheCameraModel) {
  const Camera camera(EurocLikeCamera());
  const GroundScene scene(Texture(), 0.25, camera);
  KltFrontEnd fe(FrontEndOptions{}, camera);
  CameraFrame prev;
  int tested = 0, inliers = 0, checked = 0;
  for (int k = 0; k < 8; ++k) {
    const CameraFrame frame = fe.Process(k * kFramePeriodNs, scene.Render(FlightPose(k)));
    for (const FeatureObservation& f : frame.features) {
      const Eigen::Vector2d xn = camera.Unproject(f.uv).head<2>();
      EXPECT_LT((f.xn - xn).norm(), 1e-12) << "id " << f.id;
    }
    const auto before = ById(prev);
    for (const FeatureObservation& f : frame.features) {
      const auto it = before.find(f.id);
      if (it == before.end()) continue;
      EXPECT_LT((f.uv - scene.Transfer(it->second, FlightPose(k - 1), FlightPose(k))).norm(), 0.2);
      ++checked;
    }
    if (k > 0) {
      // The ground is flat: after correct undistortion a homography explains every track.
      EXPECT_EQ(fe.last_report().geometry, GeometryCheck::kPlanar);
      tested += fe.last_report().geometry_tested;
      inliers += fe.last_report().geometry_inliers;
    }
    prev = frame;
  }
  EXPECT_GT(checked, 7 * 100);
  EXPECT_GT(static_cast<double>(inliers) / tested, 0.99) << inliers << " of " << tested;
}

// A camera that does not move: zero parallax, the homography check runs and rejects nothing.
TEST(KltFrontEnd, SmallMotionUsesHomographyCheck) {
  const GroundScene scene = DefaultScene();
  KltFrontEnd fe(FrontEndOptions{}, scene.camera());
  CameraPose pose;
  std::set<std::uint64_t> first;
  for (int k = 0; k < 5; ++k) {
    pose.c_N.x() = 0.02 * k;  // 0.05 px per frame
    const CameraFrame frame = fe.Process(k * kFramePeriodNs, scene.Render(pose));
    if (k == 0) {
      for (const FeatureObservation& f : frame.features) first.insert(f.id);
      continue;
    }
    const FrameReport& r = fe.last_report();
    EXPECT_EQ(r.geometry, GeometryCheck::kHomography);
    EXPECT_LT(r.median_parallax_px, 0.5);
    EXPECT_EQ(r.geometry_inliers, r.geometry_tested);
    EXPECT_EQ(frame.features.size(), first.size());
  }
}

TEST(KltFrontEnd, BlackAndSaturatedFramesGiveEmptyFramesAndRecover) {
  const GroundScene scene = DefaultScene();
  KltFrontEnd fe(FrontEndOptions{}, scene.camera());
  TimeNs t = 0;
  int k = 0;
  std::uint64_t max_id = 0;
  auto good = [&]() {
    CameraFrame f = fe.Process(t += kFramePeriodNs, scene.Render(FlightPose(k++)));
    for (const FeatureObservation& o : f.features) max_id = std::max(max_id, o.id);
    return f;
  };
  good();
  const std::size_t alive = good().features.size();
  const std::uint64_t lost_before = fe.stats().Ended(TrackEnd::kLost);
  for (int value : {0, 255}) {
    const std::uint64_t last_id = max_id;
    const CameraFrame blank =
        fe.Process(t += kFramePeriodNs, cv::Mat(480, 640, CV_8UC1, cv::Scalar(value)));
    EXPECT_TRUE(blank.features.empty()) << "value " << value;
    EXPECT_TRUE(fe.last_report().textureless);
    const CameraFrame back = good();
    ASSERT_GE(back.features.size(), 0.9 * 150) << "value " << value;
    for (const FeatureObservation& o : back.features) EXPECT_GT(o.id, last_id);
    good();
    good();
  }
  EXPECT_EQ(fe.stats().textureless_frames, 2u);
  EXPECT_GE(fe.stats().Ended(TrackEnd::kLost), lost_before + alive);
}

// The view jumps to an unrelated place: the old tracks cannot follow, the frame is refilled.
TEST(KltFrontEnd, AllTracksLostRedetects) {
  const GroundScene scene = DefaultScene();
  const FrontEndOptions o;
  KltFrontEnd fe(o, scene.camera());
  const CameraFrame a = fe.Process(0, scene.Render(FlightPose(0)));
  CameraPose far = FlightPose(1);
  far.c_N.x() += 250.0;  // beyond the footprint (240 m × 180 m): nothing in common
  const CameraFrame b = fe.Process(kFramePeriodNs, scene.Render(far));
  std::uint64_t max_a = 0;
  for (const FeatureObservation& f : a.features) max_a = std::max(max_a, f.id);
  int old = 0;
  for (const FeatureObservation& f : b.features) old += f.id <= max_a;
  const int ended = fe.last_report().ended[0] + fe.last_report().ended[1] +
                    fe.last_report().ended[2] + fe.last_report().ended[3];
  std::cout << "[ metric ] after the jump: " << old << " old ids of " << b.features.size() << "; "
            << ended << " tracks ended (lost " << fe.last_report().ended[0] << ", fb "
            << fe.last_report().ended[1] << ", border " << fe.last_report().ended[2] << ", ransac "
            << fe.last_report().ended[3] << "); geometry "
            << static_cast<int>(fe.last_report().geometry) << " tested "
            << fe.last_report().geometry_tested << "\n";
  EXPECT_LE(old, 0.05 * a.features.size());
  EXPECT_GE(b.features.size(), o.redetect_fraction * o.max_features);
}

TEST(KltFrontEnd, RejectsBadImages) {
  const Camera camera{CameraOptions{}};
  KltFrontEnd fe(FrontEndOptions{}, camera);
  auto message = [&](TimeNs t, const cv::Mat& img) {
    try {
      fe.Process(t, img);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string size = message(0, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)));
  EXPECT_NE(size.find("320x240"), std::string::npos) << size;
  EXPECT_NE(size.find("640x480"), std::string::npos) << size;
  const std::string colour = message(0, cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0)));
  EXPECT_NE(colour.find("CV_8UC3"), std::string::npos) << colour;
  const std::string deep = message(0, cv::Mat(480, 640, CV_16UC1, cv::Scalar(0)));
  EXPECT_NE(deep.find("CV_16UC1"), std::string::npos) << deep;
  const std::string empty = message(0, cv::Mat());
  EXPECT_NE(empty.find("empty"), std::string::npos) << empty;
  // Timestamps: strictly increasing.
  const cv::Mat img = DefaultScene().Render(CameraPose{});
  EXPECT_EQ(message(100, img), "no error");
  const std::string same = message(100, img);
  EXPECT_NE(same.find("increase"), std::string::npos) << same;
  EXPECT_NE(message(50, img).find("previous frame t_ns=100"), std::string::npos);
  EXPECT_EQ(message(101, img), "no error");
}

TEST(CorruptPoints, DisplacesTheRequestedFractionWithinRange) {
  std::vector<cv::Point2f> pts(200);
  for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = cv::Point2f(static_cast<float>(i), 5.0f);
  const std::vector<cv::Point2f> original = pts;
  Rng rng(3);
  std::vector<Eigen::Vector2d> d;
  const std::vector<int> idx = CorruptPoints(0.1, 3.0, 15.0, rng, pts, &d);
  ASSERT_EQ(idx.size(), 20u);
  ASSERT_EQ(d.size(), 20u);
  EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));
  EXPECT_EQ(std::set<int>(idx.begin(), idx.end()).size(), idx.size());
  std::set<int> moved;
  for (std::size_t c = 0; c < idx.size(); ++c) {
    const cv::Point2f delta =
        pts[static_cast<std::size_t>(idx[c])] - original[static_cast<std::size_t>(idx[c])];
    EXPECT_NEAR(delta.x, d[c].x(), 1e-4);
    EXPECT_NEAR(delta.y, d[c].y(), 1e-4);
    EXPECT_GE(d[c].norm(), 3.0 - 1e-9);
    EXPECT_LE(d[c].norm(), 15.0 + 1e-9);
    moved.insert(idx[c]);
  }
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!moved.count(static_cast<int>(i))) {
      EXPECT_EQ(pts[i], original[i]);
    }
  }
  // Same seed, same corruption.
  std::vector<cv::Point2f> again = original;
  Rng rng2(3);
  EXPECT_EQ(CorruptPoints(0.1, 3.0, 15.0, rng2, again), idx);
  EXPECT_EQ(again, pts);
}

TEST(KltFrontEnd, TrackLengthHistogramCountsFinishedAndAlive) {
  const GroundScene scene = DefaultScene();
  KltFrontEnd fe(FrontEndOptions{}, scene.camera());
  for (int k = 0; k < 15; ++k) fe.Process(k * kFramePeriodNs, scene.Render(FlightPose(k)));
  const std::vector<int> alive = fe.AliveTrackLengths();
  const std::vector<std::uint64_t> finished = fe.TrackLengthHistogram(false);
  const std::vector<std::uint64_t> all = fe.TrackLengthHistogram(true);
  std::uint64_t n_finished = 0, n_all = 0;
  for (std::uint64_t c : finished) n_finished += c;
  for (std::uint64_t c : all) n_all += c;
  EXPECT_EQ(n_all, n_finished + alive.size());
  EXPECT_EQ(n_all, fe.stats().tracks_started);
  // The first frame's tracks that survived were seen in all 15 frames.
  EXPECT_EQ(*std::max_element(alive.begin(), alive.end()), 15);
  ASSERT_GT(all.size(), 15u);
  EXPECT_GT(all[15], 50u);
}

}  // namespace
}  // namespace vigil
