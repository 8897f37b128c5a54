#include "vigil/frontend/klt_tracker.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <sstream>

#include "vigil/core/error.h"
#include "vigil/core/stats.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

std::string DescribeType(int type) {
  const int depth = CV_MAT_DEPTH(type);
  static const char* const kDepths[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
  std::ostringstream os;
  os << "CV_" << (depth >= 0 && depth < 8 ? kDepths[depth] : "?") << "C" << CV_MAT_CN(type);
  return os.str();
}

int OpenCvMethod(RansacMethod method) {
  switch (method) {
    case RansacMethod::kLmeds:
      return cv::LMEDS;
    case RansacMethod::kUsac:
      return cv::USAC_DEFAULT;
    case RansacMethod::kRansac:
      break;
  }
  return cv::RANSAC;
}

}  // namespace

const char* TrackEndName(TrackEnd reason) {
  switch (reason) {
    case TrackEnd::kLost:
      return "lost";
    case TrackEnd::kForwardBackward:
      return "forward_backward";
    case TrackEnd::kBorder:
      return "border";
    case TrackEnd::kRansac:
      return "ransac";
  }
  return "?";
}

std::vector<int> CorruptPoints(double fraction, double min_px, double max_px, Rng& rng,
                               std::vector<cv::Point2f>& points,
                               std::vector<Eigen::Vector2d>* displacements) {
  VIGIL_CHECK(fraction >= 0.0 && fraction <= 1.0, "corruption fraction outside [0, 1]");
  VIGIL_CHECK(min_px >= 0.0 && max_px >= min_px, "corruption range");
  const int n = static_cast<int>(points.size());
  const int k = std::min(n, static_cast<int>(std::lround(fraction * n)));
  // Partial Fisher-Yates: the first k entries of `order` are a uniform sample without replacement.
  std::vector<int> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  for (int i = 0; i < k; ++i) {
    const int j = std::min(n - 1, i + static_cast<int>(rng.Uniform(0.0, n - i)));
    std::swap(order[static_cast<std::size_t>(i)], order[static_cast<std::size_t>(j)]);
  }
  std::vector<int> chosen(order.begin(), order.begin() + k);
  std::sort(chosen.begin(), chosen.end());
  if (displacements) displacements->clear();
  for (int i : chosen) {
    const double length = rng.Uniform(min_px, max_px);
    const double angle = rng.Uniform(0.0, 2.0 * kPi);
    const Eigen::Vector2d d(length * std::cos(angle), length * std::sin(angle));
    points[static_cast<std::size_t>(i)].x += static_cast<float>(d.x());
    points[static_cast<std::size_t>(i)].y += static_cast<float>(d.y());
    if (displacements) displacements->push_back(d);
  }
  return chosen;
}

KltFrontEnd::KltFrontEnd(const FrontEndOptions& options, const Camera& camera)
    : options_(options), camera_(camera), corrupt_rng_(options.corrupt_seed) {
  options_.Validate("frontend");
}

void KltFrontEnd::CheckInput(TimeNs t_ns, const cv::Mat& grey_image) const {
  const std::string at = "frontend: image at t_ns=" + std::to_string(t_ns);
  if (grey_image.empty()) throw InputError(at + " is empty");
  if (grey_image.type() != CV_8UC1) {
    throw InputError(at + " has type " + DescribeType(grey_image.type()) +
                     ", expected 8-bit single-channel CV_8UC1 (load it with cv::IMREAD_GRAYSCALE)");
  }
  const CameraOptions& c = camera_.options();
  if (grey_image.cols != c.width || grey_image.rows != c.height) {
    throw InputError(at + " is " + std::to_string(grey_image.cols) + "x" +
                     std::to_string(grey_image.rows) + " px but the camera calibration is " +
                     std::to_string(c.width) + "x" + std::to_string(c.height) + " px");
  }
  if (last_t_ns_ && t_ns <= *last_t_ns_) {
    throw InputError(at + ": timestamps must increase strictly (previous frame t_ns=" +
                     std::to_string(*last_t_ns_) + ")");
  }
}

void KltFrontEnd::EndTrack(const Track& track, TrackEnd reason, bool corrupted) {
  const int r = static_cast<int>(reason);
  ++stats_.ended[static_cast<std::size_t>(r)];
  ++report_.ended[static_cast<std::size_t>(r)];
  if (corrupted) ++stats_.corrupted_ended[static_cast<std::size_t>(r)];
  const auto length = static_cast<std::size_t>(track.length);
  if (stats_.finished_lengths.size() <= length) stats_.finished_lengths.resize(length + 1, 0);
  ++stats_.finished_lengths[length];
}

bool KltFrontEnd::Textureless() const {
  // The coarsest pyramid level (images at even indices when derivatives are stored) is a cheap,
  // smoothed proxy for the whole frame.
  const cv::Mat& coarse = pyramid_[pyramid_.size() - 2];
  cv::Scalar mean, stddev;
  cv::meanStdDev(coarse, mean, stddev);
  return stddev[0] < options_.min_image_std;
}

CameraFrame KltFrontEnd::Process(TimeNs t_ns, const cv::Mat& grey_image,
                                 const std::optional<Eigen::Matrix3d>& R_C1C0) {
  CheckInput(t_ns, grey_image);
  last_t_ns_ = t_ns;
  ++stats_.frames;
  report_ = FrameReport{};

  const cv::Size window(options_.window_size_px, options_.window_size_px);
  // tryReuseInputImage = false: the pyramid must not alias the caller's buffer, which is kept as
  // the previous frame.
  cv::buildOpticalFlowPyramid(grey_image, pyramid_, window, options_.pyramid_levels,
                              /*withDerivatives=*/true, cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT,
                              /*tryReuseInputImage=*/false);

  CameraFrame frame;
  frame.t_ns = t_ns;
  if (Textureless()) {
    report_.textureless = true;
    ++stats_.textureless_frames;
    for (const Track& track : tracks_) EndTrack(track, TrackEnd::kLost, false);
    tracks_.clear();
  } else {
    if (!tracks_.empty()) TrackIntoCurrent(R_C1C0);
    const double wanted = options_.redetect_fraction * options_.max_features;
    if (static_cast<double>(tracks_.size()) < wanted) Detect(grey_image);
    frame.features.reserve(tracks_.size());
    for (const Track& track : tracks_) {
      frame.features.push_back({track.id, Eigen::Vector2d(track.uv.x, track.uv.y), track.xn});
    }
  }
  std::swap(prev_pyramid_, pyramid_);
  return frame;
}

void KltFrontEnd::TrackIntoCurrent(const std::optional<Eigen::Matrix3d>& R_C1C0) {
  const std::size_t n = tracks_.size();
  report_.tracked_in = static_cast<int>(n);
  std::vector<cv::Point2f> prev(n), predicted(n);
  for (std::size_t i = 0; i < n; ++i) {
    prev[i] = tracks_[i].uv;
    predicted[i] = prev[i];
    if (!R_C1C0) continue;
    // Rotation-only prediction: the ray of the feature in C0 expressed in C1.
    const Eigen::Vector3d ray_C1 = *R_C1C0 * tracks_[i].xn.homogeneous();
    const std::optional<Eigen::Vector2d> uv = camera_.Project(ray_C1);
    if (uv && camera_.InImage(*uv)) {
      predicted[i] = cv::Point2f(static_cast<float>(uv->x()), static_cast<float>(uv->y()));
    }
  }

  const cv::Size window(options_.window_size_px, options_.window_size_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  options_.max_iterations, options_.epsilon_px);
  std::vector<cv::Point2f> cur = predicted;
  std::vector<unsigned char> status;
  cv::calcOpticalFlowPyrLK(prev_pyramid_, pyramid_, prev, cur, status, cv::noArray(), window,
                           options_.pyramid_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW,
                           options_.min_eigen);

  // Per point: its fate so far and whether the test hook moved it.
  std::vector<std::optional<TrackEnd>> end(n);
  std::vector<int> corrupt_slot(n, -1);  // index into report_.corrupted
  for (std::size_t i = 0; i < n; ++i) {
    if (!status[i]) end[i] = TrackEnd::kLost;
  }
  auto alive = [&]() {
    std::vector<std::size_t> idx;
    idx.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (!end[i]) idx.push_back(i);
    }
    return idx;
  };
  auto corrupt = [&]() {
    const std::vector<std::size_t> idx = alive();
    std::vector<cv::Point2f> pts(idx.size());
    for (std::size_t j = 0; j < idx.size(); ++j) pts[j] = cur[idx[j]];
    std::vector<Eigen::Vector2d> d;
    const std::vector<int> chosen =
        CorruptPoints(options_.corrupt_fraction, options_.corrupt_min_px, options_.corrupt_max_px,
                      corrupt_rng_, pts, &d);
    for (std::size_t c = 0; c < chosen.size(); ++c) {
      const std::size_t i = idx[static_cast<std::size_t>(chosen[c])];
      cur[i] = pts[static_cast<std::size_t>(chosen[c])];
      corrupt_slot[i] = static_cast<int>(report_.corrupted.size());
      report_.corrupted.push_back({tracks_[i].id, d[c], std::nullopt});
      ++stats_.corrupted;
    }
  };
  const bool corrupting = options_.corrupt_fraction > 0.0;
  if (corrupting && options_.corrupt_stage == CorruptStage::kTracking) corrupt();

  // Forward-backward check: track the new positions back into the previous frame, starting from
  // where the features were.
  {
    const std::vector<std::size_t> idx = alive();
    std::vector<cv::Point2f> fwd(idx.size()), back(idx.size());
    for (std::size_t j = 0; j < idx.size(); ++j) {
      fwd[j] = cur[idx[j]];
      back[j] = prev[idx[j]];
    }
    if (!idx.empty()) {
      std::vector<unsigned char> back_status;
      cv::calcOpticalFlowPyrLK(pyramid_, prev_pyramid_, fwd, back, back_status, cv::noArray(),
                               window, options_.pyramid_levels, criteria,
                               cv::OPTFLOW_USE_INITIAL_FLOW, options_.min_eigen);
      const double thr2 = options_.fb_threshold_px * options_.fb_threshold_px;
      for (std::size_t j = 0; j < idx.size(); ++j) {
        const cv::Point2f e = back[j] - prev[idx[j]];
        if (!back_status[j] || static_cast<double>(e.dot(e)) > thr2) {
          end[idx[j]] = TrackEnd::kForwardBackward;
        }
      }
    }
  }
  if (corrupting && options_.corrupt_stage == CorruptStage::kGeometry) corrupt();

  std::vector<Eigen::Vector2d> xn(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (end[i]) continue;
    const Eigen::Vector2d uv(cur[i].x, cur[i].y);
    if (!uv.allFinite() || !camera_.InImage(uv, options_.border_px)) {
      end[i] = TrackEnd::kBorder;
      continue;
    }
    xn[i] = camera_.Unproject(uv).head<2>();
  }

  // Geometric check on the survivors.
  const std::vector<std::size_t> idx = alive();
  report_.geometry_tested = static_cast<int>(idx.size());
  report_.geometry_inliers = static_cast<int>(idx.size());
  bool unverified = false;
  if (options_.geometric_model == GeometricModel::kNone) {
    report_.geometry = GeometryCheck::kNone;
  } else if (static_cast<int>(idx.size()) < options_.ransac_min_points) {
    report_.geometry = GeometryCheck::kTooFewPoints;
    unverified = true;
  } else {
    std::vector<double> parallax(idx.size());
    std::vector<cv::Point2d> x0(idx.size()), x1(idx.size());
    for (std::size_t j = 0; j < idx.size(); ++j) {
      const std::size_t i = idx[j];
      const cv::Point2f d = cur[i] - predicted[i];
      parallax[j] = std::hypot(d.x, d.y);
      x0[j] = cv::Point2d(tracks_[i].xn.x(), tracks_[i].xn.y());
      x1[j] = cv::Point2d(xn[i].x(), xn[i].y());
    }
    report_.median_parallax_px = UpperMedian(parallax);
    const double f = 0.5 * (camera_.fx() + camera_.fy());
    const double thr_n = options_.ransac_threshold_px / f;  // px -> normalised units
    const int method = OpenCvMethod(options_.ransac_method);
    auto count = [](const std::vector<unsigned char>& mask) {
      return static_cast<int>(
          std::count_if(mask.begin(), mask.end(), [](unsigned char m) { return m != 0; }));
    };
    auto homography = [&](std::vector<unsigned char>& mask) {
      const cv::Mat H = cv::findHomography(
          x0, x1, method, thr_n, mask, options_.ransac_max_iterations, options_.ransac_confidence);
      return !H.empty() && mask.size() == idx.size();
    };
    std::vector<unsigned char> inlier;
    bool ok = false;
    if (report_.median_parallax_px < options_.min_parallax_px) {
      report_.geometry = GeometryCheck::kHomography;
      ok = homography(inlier);
    } else {
      cv::Mat model;
      if (options_.geometric_model == GeometricModel::kEssential) {
        report_.geometry = GeometryCheck::kEssential;
        model = cv::findEssentialMat(x0, x1, cv::Mat::eye(3, 3, CV_64F), method,
                                     options_.ransac_confidence, thr_n,
                                     options_.ransac_max_iterations, inlier);
      } else {
        // Ideal (undistorted) pixels, so that the threshold is in pixels as OpenCV expects.
        report_.geometry = GeometryCheck::kFundamental;
        const CameraOptions& c = camera_.options();
        std::vector<cv::Point2d> u0(idx.size()), u1(idx.size());
        for (std::size_t j = 0; j < idx.size(); ++j) {
          u0[j] = cv::Point2d(c.fx * x0[j].x + c.cx, c.fy * x0[j].y + c.cy);
          u1[j] = cv::Point2d(c.fx * x1[j].x + c.cx, c.fy * x1[j].y + c.cy);
        }
        model = cv::findFundamentalMat(u0, u1, method, options_.ransac_threshold_px,
                                       options_.ransac_confidence, options_.ransac_max_iterations,
                                       inlier);
      }
      ok = !model.empty() && inlier.size() == idx.size();
      if (ok && options_.select_planar_model) {
        std::vector<unsigned char> planar;
        if (homography(planar) && count(planar) >= options_.planar_inlier_ratio * count(inlier)) {
          report_.geometry = GeometryCheck::kPlanar;
          inlier = std::move(planar);
        }
      }
    }
    if (!ok) {
      report_.geometry = GeometryCheck::kFailed;  // degenerate points: no model
      unverified = true;
    } else if (count(inlier) < options_.ransac_min_points) {
      report_.geometry = GeometryCheck::kTooFewPoints;
      unverified = true;
    } else {
      for (std::size_t j = 0; j < idx.size(); ++j) {
        if (!inlier[j]) end[idx[j]] = TrackEnd::kRansac;
      }
      report_.geometry_inliers = count(inlier);
    }
  }
  if (unverified && options_.drop_unverified) {
    for (std::size_t i : idx) end[i] = TrackEnd::kRansac;
    report_.geometry_inliers = 0;
  }

  std::vector<Track> kept;
  kept.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (corrupt_slot[i] >= 0) {
      report_.corrupted[static_cast<std::size_t>(corrupt_slot[i])].ended = end[i];
    }
    if (end[i]) {
      EndTrack(tracks_[i], *end[i], corrupt_slot[i] >= 0);
      continue;
    }
    Track t = tracks_[i];
    t.uv = cur[i];
    t.xn = xn[i];
    ++t.length;
    kept.push_back(t);
  }
  tracks_ = std::move(kept);
}

void KltFrontEnd::Detect(const cv::Mat& grey_image) {
  const int W = grey_image.cols;
  const int H = grey_image.rows;
  const int cols = options_.grid_cols;
  const int rows = options_.grid_rows;
  const int cells = cols * rows;
  const int per_cell = (options_.max_features + cells - 1) / cells;
  auto cell_of = [&](const cv::Point2f& p) {
    const int cx = std::clamp(static_cast<int>(p.x * cols / W), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(p.y * rows / H), 0, rows - 1);
    return cy * cols + cx;
  };
  std::vector<int> count(static_cast<std::size_t>(cells), 0);
  for (const Track& t : tracks_) ++count[static_cast<std::size_t>(cell_of(t.uv))];

  // Mask: 255 where a new corner may go; away from the border and from existing tracks.
  mask_.create(H, W, CV_8UC1);
  mask_.setTo(0);
  const int b = static_cast<int>(std::ceil(options_.border_px));
  if (W - 2 * b <= 0 || H - 2 * b <= 0) return;
  mask_(cv::Rect(b, b, W - 2 * b, H - 2 * b)).setTo(255);
  const int radius = static_cast<int>(std::lround(options_.min_distance_px));
  for (const Track& t : tracks_) {
    cv::circle(
        mask_,
        cv::Point(static_cast<int>(std::lround(t.uv.x)), static_cast<int>(std::lround(t.uv.y))),
        radius, cv::Scalar(0), cv::FILLED);
  }

  // Per-cell quotas by water-filling: a common level rises one feature at a time, emptiest cells
  // first, until the budget is spent, so that a budget smaller than cells × per_cell is shared
  // evenly. A cell whose texture yields fewer corners leaves its share unused in this frame.
  std::vector<int> order(static_cast<std::size_t>(cells));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int c) {
    return count[static_cast<std::size_t>(a)] < count[static_cast<std::size_t>(c)];
  });
  std::vector<int> quota(static_cast<std::size_t>(cells), 0);
  int budget = options_.max_features - static_cast<int>(tracks_.size());
  for (int level = 1; level <= per_cell && budget > 0; ++level) {
    for (int cell : order) {
      if (budget <= 0) break;
      const auto c = static_cast<std::size_t>(cell);
      if (count[c] + quota[c] < level) {
        ++quota[c];
        --budget;
      }
    }
  }
  std::vector<cv::Point2f> corners;
  for (int cell : order) {
    const int need = quota[static_cast<std::size_t>(cell)];
    if (need <= 0) continue;
    const int cx = cell % cols;
    const int cy = cell / cols;
    const int x0 = cx * W / cols, x1 = (cx + 1) * W / cols;
    const int y0 = cy * H / rows, y1 = (cy + 1) * H / rows;
    const cv::Rect roi(x0, y0, x1 - x0, y1 - y0);
    if (cv::countNonZero(mask_(roi)) == 0) continue;
    cv::goodFeaturesToTrack(grey_image(roi), corners, need, options_.quality_level,
                            options_.min_distance_px, mask_(roi), options_.block_size_px,
                            /*useHarrisDetector=*/false);
    for (const cv::Point2f& c : corners) {
      Track t;
      t.id = next_id_++;
      t.uv = c + cv::Point2f(static_cast<float>(x0), static_cast<float>(y0));
      t.xn = camera_.Unproject(Eigen::Vector2d(t.uv.x, t.uv.y)).head<2>();
      t.length = 1;
      tracks_.push_back(t);
      cv::circle(
          mask_,
          cv::Point(static_cast<int>(std::lround(t.uv.x)), static_cast<int>(std::lround(t.uv.y))),
          radius, cv::Scalar(0), cv::FILLED);
      ++report_.detected;
      ++stats_.tracks_started;
    }
  }
}

std::vector<int> KltFrontEnd::AliveTrackLengths() const {
  std::vector<int> lengths;
  lengths.reserve(tracks_.size());
  for (const Track& t : tracks_) lengths.push_back(t.length);
  return lengths;
}

std::vector<std::uint64_t> KltFrontEnd::TrackLengthHistogram(bool include_alive) const {
  std::vector<std::uint64_t> h = stats_.finished_lengths;
  if (include_alive) {
    for (const Track& t : tracks_) {
      const auto length = static_cast<std::size_t>(t.length);
      if (h.size() <= length) h.resize(length + 1, 0);
      ++h[length];
    }
  }
  return h;
}

}  // namespace vigil
