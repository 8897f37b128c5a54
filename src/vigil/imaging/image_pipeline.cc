#include "vigil/imaging/image_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>

#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/render/flight.h"
#include "vigil/render/image_folder.h"
#include "vigil/render/renderer.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

/// Runs the front end frame by frame and keeps the timings; the caller supplies the images.
class Tracker {
 public:
  Tracker(const ImagePipelineOptions& options, const Camera& camera, const Dataset& data,
          std::string source)
      : options_(options), klt_(options.frontend, camera), R_CB_(camera.R_CB()), imu_(data.imu) {
    stats_.source = std::move(source);
    stats_.pixel_sigma_px = options.pixel_sigma_px;
  }

  /// Tracks one image made in `image_s` seconds; `what` names it in errors.
  void Process(TimeNs t_ns, const cv::Mat& image, double image_s, const std::string& what) {
    std::optional<Eigen::Matrix3d> R_C1C0;
    if (options_.use_gyro_prior && last_t_ns_ && !imu_.empty()) {
      R_C1C0 = CameraRotationPrior(imu_, R_CB_, *last_t_ns_, t_ns);
    }
    const Clock::time_point start = Clock::now();
    CameraFrame frame;
    try {
      frame = klt_.Process(t_ns, image, R_C1C0);
    } catch (const InputError& e) {
      throw InputError(what + ": " + e.what());
    }
    frontend_ms_.push_back(1e3 * Seconds(start, Clock::now()));
    stats_.image_s += image_s;
    stats_.observations += frame.features.size();
    if (frame.features.empty()) ++stats_.frames_without_features;
    frames_.push_back(std::move(frame));
    last_t_ns_ = t_ns;
  }

  /// Moves the frames into `data` and returns the statistics.
  ImagePipelineStats Finish(Dataset& data) {
    stats_.frames = frames_.size();
    stats_.tracks = klt_.stats();
    stats_.track_lengths = klt_.TrackLengthHistogram(/*include_alive=*/true);
    if (!frontend_ms_.empty()) {
      double sum = 0.0;
      for (const double ms : frontend_ms_) sum += ms;
      stats_.frontend_s = 1e-3 * sum;
      stats_.frontend_ms_mean = sum / static_cast<double>(frontend_ms_.size());
      std::vector<double> sorted = frontend_ms_;
      std::sort(sorted.begin(), sorted.end());
      const std::size_t i99 =
          static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(sorted.size()))) - 1;
      stats_.frontend_ms_p99 = sorted[std::min(i99, sorted.size() - 1)];
      stats_.image_ms_mean = 1e3 * stats_.image_s / static_cast<double>(frontend_ms_.size());
    }
    data.frames = std::move(frames_);
    data.camera = klt_.camera().options();
    data.pixel_sigma_px = options_.pixel_sigma_px;
    return stats_;
  }

 private:
  const ImagePipelineOptions& options_;
  KltFrontEnd klt_;
  Eigen::Matrix3d R_CB_;
  const std::vector<ImuSample>& imu_;
  std::optional<TimeNs> last_t_ns_;
  std::vector<CameraFrame> frames_;
  std::vector<double> frontend_ms_;
  ImagePipelineStats stats_;
};

/// Progress of a stage mapped onto [lo, hi] of the whole run.
ProgressFn Stage(const ProgressFn& progress, double lo, double hi) {
  if (!progress) return {};
  return [progress, lo, hi](double f) { progress(lo + (hi - lo) * f); };
}

constexpr double kImageStageShare = 0.9;  // of the progress bar: images and tracking

ImageRun RunOnFrames(const Dataset& data, const Config& config, ImagePipelineStats stats,
                     const ProgressFn& progress, TrajectorySmoother* smoother) {
  ImageRun run;
  run.images = std::move(stats);
  run.record = RunFilter(data, config, Stage(progress, kImageStageShare, 1.0), nullptr, smoother);
  const double busy_s = run.images.frontend_s + run.record.metrics.wall_s;
  run.realtime_factor = busy_s > 0.0 ? run.record.metrics.flight_s / busy_s : 0.0;
  return run;
}

fs::path CameraFolderOf(const std::string& dataset_dir) {
  const fs::path mav0 = fs::path(dataset_dir) / "mav0";
  std::error_code ec;
  return fs::is_directory(mav0, ec) ? mav0 / "cam0" : fs::path(dataset_dir) / "cam0";
}

}  // namespace

Eigen::Matrix3d GyroRotation(const std::vector<ImuSample>& imu, TimeNs t0_ns, TimeNs t1_ns) {
  Eigen::Matrix3d R_B0B1 = Eigen::Matrix3d::Identity();
  if (imu.empty() || t1_ns <= t0_ns) return R_B0B1;
  const auto later = [](TimeNs t, const ImuSample& s) { return t < s.t_ns; };
  // The rate at t: linear between the bracketing samples, held outside the span.
  auto rate_at = [&](TimeNs t) -> Eigen::Vector3d {
    const auto b = std::upper_bound(imu.begin(), imu.end(), t, later);
    if (b == imu.begin()) return imu.front().w_B;
    if (b == imu.end()) return imu.back().w_B;
    const ImuSample& a = *(b - 1);
    const double s = static_cast<double>(t - a.t_ns) / static_cast<double>(b->t_ns - a.t_ns);
    return (1.0 - s) * a.w_B + s * b->w_B;
  };
  // Pieces between t0, the samples strictly inside (t0, t1), and t1.
  auto next = std::upper_bound(imu.begin(), imu.end(), t0_ns, later);
  TimeNs a = t0_ns;
  while (a < t1_ns) {
    const TimeNs b = (next != imu.end() && next->t_ns < t1_ns) ? (next++)->t_ns : t1_ns;
    R_B0B1 = R_B0B1 * Exp(0.5 * (rate_at(a) + rate_at(b)) * ToSeconds(b - a));
    a = b;
  }
  return R_B0B1;
}

Eigen::Matrix3d CameraRotationPrior(const std::vector<ImuSample>& imu, const Eigen::Matrix3d& R_CB,
                                    TimeNs t0_ns, TimeNs t1_ns) {
  return R_CB * GyroRotation(imu, t0_ns, t1_ns).transpose() * R_CB.transpose();
}

ImagePipelineStats RenderAndTrack(Dataset& data, const ImagePipelineOptions& options,
                                  const CameraOptions& camera, double rate_hz,
                                  const ProgressFn& progress) {
  options.Validate("images");
  const Camera cam(camera);
  const GroundRenderer renderer(options.render, cam);
  Tracker tracker(options, cam, data, "render");
  const std::vector<std::size_t> ticks = CameraSampleIndices(data.truth, rate_hz);
  const std::vector<TimeNs> offsets = renderer.ExposureOffsets();
  std::vector<BodyPose> poses;
  const std::size_t progress_every = std::max<std::size_t>(1, ticks.size() / 200);
  for (std::size_t j = 0; j < ticks.size(); ++j) {
    const TruthSample& s = data.truth[ticks[j]];
    const Clock::time_point start = Clock::now();
    poses.clear();
    for (const TimeNs dt : offsets) poses.push_back(InterpolatePose(data.truth, s.t_ns + dt));
    const cv::Mat image = renderer.RenderSensor(s.t_ns, poses);
    const double image_s = Seconds(start, Clock::now());
    tracker.Process(s.t_ns, image, image_s, "rendered frame at " + std::to_string(s.t_ns) + " ns");
    if (progress && j % progress_every == 0) {
      progress(static_cast<double>(j) / static_cast<double>(ticks.size()));
    }
  }
  return tracker.Finish(data);
}

ImagePipelineStats TrackImageFolder(Dataset& data, const ImagePipelineOptions& options,
                                    const std::string& cam_dir, const ProgressFn& progress) {
  options.Validate("images");
  const ImageFolder folder(cam_dir);
  std::optional<CameraOptions> camera = folder.camera() ? folder.camera() : data.camera;
  if (!camera) {
    throw InputError(cam_dir + ": no camera calibration (sensor.yaml) for the images");
  }
  const Camera cam(*camera);
  Tracker tracker(options, cam, data, "folder");
  const TimeNs t_first = data.imu.empty() ? 0 : data.imu.front().t_ns;
  const TimeNs t_last = data.imu.empty() ? 0 : data.imu.back().t_ns;
  const std::size_t progress_every = std::max<std::size_t>(1, folder.size() / 200);
  for (std::size_t i = 0; i < folder.size(); ++i) {
    const ImageFrame& f = folder.frame(i);
    if (!data.imu.empty() && (f.t_ns < t_first || f.t_ns > t_last)) continue;
    const Clock::time_point start = Clock::now();
    const cv::Mat image = folder.Load(i);
    tracker.Process(f.t_ns, image, Seconds(start, Clock::now()), f.path);
    if (progress && i % progress_every == 0) {
      progress(static_cast<double>(i) / static_cast<double>(folder.size()));
    }
  }
  return tracker.Finish(data);
}

ImageSource ResolveImageSource(const ImagePipelineOptions& options, const std::string& dataset_dir,
                               bool dataset_has_frames) {
  if (options.source != ImageSource::kAuto) return options.source;
  if (dataset_dir.empty() || dataset_has_frames) return ImageSource::kNone;
  std::error_code ec;
  const fs::path cam_dir =
      options.folder.empty() ? CameraFolderOf(dataset_dir) : fs::path(options.folder);
  return fs::is_regular_file(cam_dir / "data.csv", ec) ? ImageSource::kFolder : ImageSource::kNone;
}

ImageRun RunScenarioWithImages(const Config& config, std::uint64_t seed,
                               const std::vector<PoseSample>& file_poses,
                               const ProgressFn& progress, TrajectorySmoother* smoother) {
  Config seeded = config;
  seeded.run.seed = seed;
  seeded.Validate();
  seeded.images.source = ResolveImageSource(seeded.images, "", false);
  const ImageSource source = seeded.images.source;
  if (source == ImageSource::kFolder) {
    throw InputError(
        "images.source: folder needs a dataset (--dataset); a simulated scenario "
        "has images only with images.source = render");
  }
  ImageRun run;
  if (source == ImageSource::kNone) {
    const Dataset data = Simulate(seeded.sim, seed, file_poses);
    run.record = RunFilter(data, seeded, Stage(progress, 0.0, 1.0), nullptr, smoother);
    run.record.seed = seed;
    run.realtime_factor = run.record.metrics.realtime_factor;
    return run;
  }
  SimOptions sim = seeded.sim;
  sim.camera_sim.enabled = false;  // the frames come from the images, not from landmarks
  Dataset data = Simulate(sim, seed, file_poses);
  ImagePipelineStats stats =
      RenderAndTrack(data, seeded.images, sim.camera_sim.camera, sim.camera_sim.rate_hz,
                     Stage(progress, 0.0, kImageStageShare));
  run = RunOnFrames(data, seeded, std::move(stats), progress, smoother);
  run.record.seed = seed;
  return run;
}

ImageRun RunDatasetWithImages(Dataset data, const Config& config, const std::string& dataset_dir,
                              const ProgressFn& progress, TrajectorySmoother* smoother) {
  config.Validate();
  const ImageSource source = ResolveImageSource(config.images, dataset_dir, !data.frames.empty());
  ImageRun run;
  if (source == ImageSource::kNone) {
    run.record = RunFilter(data, config, progress, nullptr, smoother);
    run.realtime_factor = run.record.metrics.realtime_factor;
    return run;
  }
  ImagePipelineStats stats;
  if (source == ImageSource::kFolder) {
    const std::string cam_dir =
        config.images.folder.empty() ? CameraFolderOf(dataset_dir).string() : config.images.folder;
    stats = TrackImageFolder(data, config.images, cam_dir, Stage(progress, 0.0, kImageStageShare));
  } else {
    stats = RenderAndTrack(data, config.images, config.sim.camera_sim.camera,
                           config.sim.camera_sim.rate_hz, Stage(progress, 0.0, kImageStageShare));
  }
  return RunOnFrames(data, config, std::move(stats), progress, smoother);
}

}  // namespace vigil
