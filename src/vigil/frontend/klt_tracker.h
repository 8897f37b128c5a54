// KLT front end: Shi-Tomasi corners detected per grid cell, pyramidal Lucas-Kanade tracking with an
// optional gyro rotation prior, a forward-backward check, geometric outlier rejection (RANSAC on
// the essential matrix of undistorted normalised points; a homography instead when the parallax is
// too small or the scene is planar, as flat ground seen from altitude is) and undistortion through
// the camera model. Output: vigil::CameraFrame (sensors/types.h), the observation type the filter
// consumes; OpenCV stays inside this module and the renderer.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vigil/core/random.h"
#include "vigil/core/time.h"
#include "vigil/sensors/camera.h"
#include "vigil/sensors/types.h"
#include "vigil/vision_options/frontend_options.h"

namespace vigil {

/// Why a track ended. A track that ends is never revived: its id is retired.
enum class TrackEnd : int {
  kLost = 0,             ///< LK failed (status 0) or the frame was textureless
  kForwardBackward = 1,  ///< round-trip error above fb_threshold_px, or the backward LK failed
  kBorder = 2,           ///< tracked position within border_px of the image edge
  kRansac = 3,           ///< outlier of the essential / fundamental / homography model, or
                         ///< unverifiable (drop_unverified)
};
inline constexpr int kNumTrackEnds = 4;
const char* TrackEndName(TrackEnd reason);

/// Which geometric check a frame went through.
enum class GeometryCheck {
  kNone,          ///< geometric_model = none
  kTooFewPoints,  ///< fewer than ransac_min_points survivors, or fewer inliers

  kEssential,
  kFundamental,
  kHomography,  ///< median parallax below min_parallax_px
  kPlanar,      ///< homography preferred over E / F (select_planar_model)
  kFailed,      ///< the estimator found no model (degenerate points)
};

/// Counters over the whole run.
struct TrackStats {
  std::uint64_t frames = 0;
  std::uint64_t textureless_frames = 0;
  std::uint64_t tracks_started = 0;
  std::array<std::uint64_t, kNumTrackEnds> ended{};  ///< finished tracks by TrackEnd
  /// finished_lengths[L]: finished tracks observed in exactly L frames (index 0 unused).
  std::vector<std::uint64_t> finished_lengths;
  // Test hook bookkeeping (zero unless corrupt_fraction > 0).
  std::uint64_t corrupted = 0;                                 ///< points displaced
  std::array<std::uint64_t, kNumTrackEnds> corrupted_ended{};  ///< ... and ended in that frame

  std::uint64_t Ended(TrackEnd reason) const { return ended[static_cast<int>(reason)]; }
  std::uint64_t CorruptedEnded(TrackEnd reason) const {
    return corrupted_ended[static_cast<int>(reason)];
  }
};

/// One displaced point of the test hook, in the frame it was displaced.
struct CorruptedTrack {
  std::uint64_t id = 0;
  Eigen::Vector2d displacement_px = Eigen::Vector2d::Zero();
  std::optional<TrackEnd> ended;  ///< nullopt: the corrupted track survived every check
};

/// What happened in the last call of Process.
struct FrameReport {
  int tracked_in = 0;  ///< tracks carried from the previous frame
  std::array<int, kNumTrackEnds> ended{};
  int geometry_tested = 0;   ///< points given to the geometric check
  int geometry_inliers = 0;  ///< points it kept
  GeometryCheck geometry = GeometryCheck::kNone;
  double median_parallax_px = 0.0;  ///< median |tracked − rotation-predicted| of the tested points
  int detected = 0;                 ///< new tracks started in this frame
  bool textureless = false;
  std::vector<CorruptedTrack> corrupted;
};

/// Test hook: displaces round(fraction · n) distinct points, chosen uniformly, by a vector of
/// length uniform in [min_px, max_px] and uniform direction. Returns the indices (ascending) and
/// writes the displacements into `displacements` (same order) when given.
std::vector<int> CorruptPoints(double fraction, double min_px, double max_px, Rng& rng,
                               std::vector<cv::Point2f>& points,
                               std::vector<Eigen::Vector2d>* displacements = nullptr);

/// The KLT front end. Not thread-safe; one instance per camera.
class KltFrontEnd {
 public:
  /// Validates `options` (where = "frontend"); throws InputError when invalid.
  KltFrontEnd(const FrontEndOptions& options, const Camera& camera);

  /// Tracks the previous frame's features into `grey_image` and detects new ones.
  ///
  /// `grey_image` must be CV_8UC1 (load files with cv::IMREAD_GRAYSCALE) of the calibration's size;
  /// anything else throws InputError (no silent colour conversion: the channel order of a colour
  /// image is not known here). `t_ns` must increase strictly from call to call (InputError).
  ///
  /// `R_C1C0` is the rotation of the camera from the previous frame C0 to this frame C1 in the
  /// monogram convention: it maps C0 coordinates to C1 coordinates, p_C1 = R_C1C0 p_C0 (+ the
  /// translation, ignored here). From the body rate ω_B of the gyro over Δt:
  /// R_C1C0 = R_CB Exp(−ω_B Δt) R_CBᵀ. Each feature's position is predicted as
  /// Project(R_C1C0 · Unproject(uv0)) and given to LK as its initial flow; without it the
  /// prediction is the previous position.
  ///
  /// A textureless frame (grey-level σ < min_image_std: black, saturated) ends every track and
  /// returns no features; the next good frame starts new tracks.
  CameraFrame Process(TimeNs t_ns, const cv::Mat& grey_image,
                      const std::optional<Eigen::Matrix3d>& R_C1C0 = std::nullopt);

  const TrackStats& stats() const { return stats_; }
  const FrameReport& last_report() const { return report_; }
  /// Lengths (frames observed so far) of the tracks alive after the last frame.
  std::vector<int> AliveTrackLengths() const;
  /// finished_lengths, plus the alive tracks counted at their current length when asked.
  std::vector<std::uint64_t> TrackLengthHistogram(bool include_alive) const;
  const FrontEndOptions& options() const { return options_; }
  const Camera& camera() const { return camera_; }

 private:
  struct Track {
    std::uint64_t id = 0;
    cv::Point2f uv;      ///< pixel in the last frame
    Eigen::Vector2d xn;  ///< undistorted normalised coordinates in the last frame
    int length = 0;      ///< frames observed
  };

  void CheckInput(TimeNs t_ns, const cv::Mat& grey_image) const;
  void EndTrack(const Track& track, TrackEnd reason, bool corrupted);
  void TrackIntoCurrent(const std::optional<Eigen::Matrix3d>& R_C1C0);
  void Detect(const cv::Mat& grey_image);
  bool Textureless() const;

  FrontEndOptions options_;
  Camera camera_;
  Rng corrupt_rng_;
  std::optional<TimeNs> last_t_ns_;
  std::vector<cv::Mat> prev_pyramid_;
  std::vector<cv::Mat> pyramid_;
  cv::Mat mask_;  ///< detection mask, kept to avoid reallocation
  std::vector<Track> tracks_;
  std::uint64_t next_id_ = 0;
  TrackStats stats_;
  FrameReport report_;
};

}  // namespace vigil
