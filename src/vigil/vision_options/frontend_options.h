// Options of the KLT front end (frontend/klt_tracker.h), apart from the tracker so that the run
// configuration (pipeline/config.h) can hold them without OpenCV. Plain struct with
// Visit/Validate; its Validate is compiled into vigil_core.
#pragma once

#include <cstdint>
#include <string>

#include "vigil/core/enum_names.h"

namespace vigil {

/// The two-view model the front end fits to reject outlier tracks (none: no geometric check).
enum class GeometricModel { kEssential, kFundamental, kNone };
constexpr std::array<EnumName<GeometricModel>, 3> EnumNames(GeometricModel) {
  return {{{GeometricModel::kEssential, "essential"},
           {GeometricModel::kFundamental, "fundamental"},
           {GeometricModel::kNone, "none"}}};
}

/// The robust estimator of the two-view model (OpenCV RANSAC, LMedS or USAC).
enum class RansacMethod { kRansac, kLmeds, kUsac };
constexpr std::array<EnumName<RansacMethod>, 3> EnumNames(RansacMethod) {
  return {{{RansacMethod::kRansac, "ransac"},
           {RansacMethod::kLmeds, "lmeds"},
           {RansacMethod::kUsac, "usac"}}};
}

/// Where the test-only track corruption is applied: before the forward-backward check, or after it.
enum class CorruptStage { kTracking, kGeometry };
constexpr std::array<EnumName<CorruptStage>, 2> EnumNames(CorruptStage) {
  return {{{CorruptStage::kTracking, "tracking"}, {CorruptStage::kGeometry, "geometry"}}};
}

/// Every threshold of the front end. Pixel thresholds are in pixels of the input image.
struct FrontEndOptions {
  // Detection (cv::goodFeaturesToTrack, Shi-Tomasi minimum eigenvalue).
  int grid_cols = 8;               ///< detection grid columns
  int grid_rows = 6;               ///< detection grid rows
  int max_features = 150;          ///< tracks kept at most; each cell aims at ceil(max / cells)
  double redetect_fraction = 0.9;  ///< detect when the track count < this × max_features, (0, 1]
  double min_distance_px = 20.0;   ///< minimum distance between features (new and existing), px
  double quality_level = 0.01;     ///< corner quality relative to the best corner of its cell
  int block_size_px = 5;           ///< Shi-Tomasi averaging block, px
  /// No detection and no track closer than this to the image edge, px. Below about half the LK
  /// window the window reaches past the image and the tracks bias (up to ~1 px at 4 px).
  double border_px = 12.0;
  double min_image_std = 1.0;  ///< frames whose grey-level σ is below this are textureless

  // Tracking (cv::calcOpticalFlowPyrLK).
  /// maxLevel: 0 = no pyramid. 2 handles ~28 px of motion past the rotation prior (the flights
  /// move 3.3 px per frame). 3 cost 3.5 ms per frame on one quiet core against 2.3 ms with 2
  /// (frontend_bench), with the same image-run drift (seed 1: 0.42 / 0.38 % straight_level,
  /// 0.144 / 0.161 % zig-zag).
  int pyramid_levels = 2;
  int window_size_px = 15;       ///< square LK window side, px (odd)
  int max_iterations = 30;       ///< LK iterations per level
  double epsilon_px = 0.01;      ///< LK stops when the update is below this, px
  double min_eigen = 1e-4;       ///< LK minEigThreshold (normalised by the window area)
  double fb_threshold_px = 1.0;  ///< forward-backward round-trip error above which a track ends, px

  // Geometric outlier rejection.
  GeometricModel geometric_model = GeometricModel::kEssential;  ///< essential | fundamental | none
  RansacMethod ransac_method = RansacMethod::kRansac;           ///< ransac | lmeds | usac
  double ransac_threshold_px = 1.0;  ///< inlier distance, px (converted to normalised units)
  double ransac_confidence = 0.999;  ///< RANSAC success probability, (0, 1)
  int ransac_max_iterations = 1000;  ///< RANSAC iteration cap
  /// The geometric check needs this many points, and its model this many inliers, to vouch for
  /// a frame's tracks (3 × the 5-point minimal sample: with fewer, random tracks fit by chance).
  int ransac_min_points = 15;
  /// Tracks of a frame the check cannot vouch for (too few points, too little support, no model)
  /// end with reason kRansac; false keeps them unchecked.
  bool drop_unverified = true;
  /// Below this median parallax (flow after removing the rotation prior, if any), the essential /
  /// fundamental matrix is degenerate; a homography (exact for zero translation, pure rotation and
  /// a planar scene) is fitted instead with the same threshold, px.
  double min_parallax_px = 0.5;
  /// Planar scenes (flat ground seen from altitude) leave the essential matrix ambiguous: a second
  /// E, with its epipole at the image of the plane normal, fits every ground point too, and RANSAC
  /// may pick it, which hides outliers along its radial epipolar lines. So a homography is fitted
  /// as well and preferred when its inliers reach planar_inlier_ratio × those of E / F.
  bool select_planar_model = true;
  double planar_inlier_ratio = 0.9;  ///< (0, 1]

  // Test hook ("10 % corrupted tracks" experiment). Off in normal use (fraction 0).
  double corrupt_fraction = 0.0;  ///< fraction of tracked points displaced per frame, [0, 1]
  double corrupt_min_px = 3.0;    ///< smallest displacement, px
  double corrupt_max_px = 15.0;   ///< largest displacement, px
  CorruptStage corrupt_stage =
      CorruptStage::kGeometry;     ///< tracking (before the forward-backward check) | geometry
  std::uint64_t corrupt_seed = 1;  ///< seed of the corruption stream

  template <class V>
  void Visit(V& v) {
    v("grid_cols", grid_cols, "detection grid columns");
    v("grid_rows", grid_rows, "detection grid rows");
    v("max_features", max_features, "maximum number of tracks");
    v("redetect_fraction", redetect_fraction,
      "detect new corners when the track count falls below this fraction of max_features, (0, 1]");
    v("min_distance_px", min_distance_px, "minimum distance between features, px");
    v("quality_level", quality_level, "Shi-Tomasi quality relative to the best corner of a cell");
    v("block_size_px", block_size_px, "Shi-Tomasi averaging block, px");
    v("border_px", border_px, "image border without features, px");
    v("min_image_std", min_image_std, "grey-level σ below which a frame is textureless");
    v("pyramid_levels", pyramid_levels, "LK pyramid levels above the full image");
    v("window_size_px", window_size_px, "LK window side, px (odd)");
    v("max_iterations", max_iterations, "LK iterations per pyramid level");
    v("epsilon_px", epsilon_px, "LK convergence threshold, px");
    v("min_eigen", min_eigen, "LK minimum eigenvalue of the window's gradient matrix");
    v("fb_threshold_px", fb_threshold_px, "forward-backward round-trip error threshold, px");
    v("geometric_model", geometric_model, "essential | fundamental | none");
    v("ransac_method", ransac_method, "ransac | lmeds | usac");
    v("ransac_threshold_px", ransac_threshold_px, "RANSAC inlier threshold, px");
    v("ransac_confidence", ransac_confidence, "RANSAC confidence, (0, 1)");
    v("ransac_max_iterations", ransac_max_iterations, "RANSAC iteration cap");
    v("ransac_min_points", ransac_min_points,
      "points and model inliers the geometric check needs to vouch for a frame's tracks");
    v("drop_unverified", drop_unverified,
      "end the tracks of a frame the geometric check cannot vouch for");
    v("min_parallax_px", min_parallax_px,
      "median parallax below which a homography replaces the essential/fundamental matrix, px");
    v("select_planar_model", select_planar_model,
      "also fit a homography and prefer it when it explains nearly as many points as E/F");
    v("planar_inlier_ratio", planar_inlier_ratio,
      "homography preferred when its inliers >= this x the E/F inliers, (0, 1]");
    v("corrupt_fraction", corrupt_fraction, "test hook: fraction of tracks displaced per frame");
    v("corrupt_min_px", corrupt_min_px, "test hook: smallest displacement, px");
    v("corrupt_max_px", corrupt_max_px, "test hook: largest displacement, px");
    v("corrupt_stage", corrupt_stage, "test hook: tracking | geometry");
    v("corrupt_seed", corrupt_seed, "test hook: seed of the corruption stream");
  }
  /// Throws InputError naming "<where>.<field>" for a bad value.
  void Validate(const std::string& where) const;
};

}  // namespace vigil
