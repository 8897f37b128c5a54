// A live camera for `vigil live` (issue 16): images as they are taken, and the KLT front end run
// on them one at a time. The camera is wired to the companion computer, not to the autopilot, so
// its images are stamped in the companion's clock; the caller maps them into the autopilot's
// (link/clock_sync.h) before the filter sees them.
//
// Sources: a folder that another process writes one file per image into, named by the capture
// time in ns (`<t_ns>.png`, .jpg, .pgm, .bmp, .tif), each made visible whole (written under
// another name and renamed, or closed after writing): the folder is watched with inotify and the
// images that existed before the watch started are not taken. Or an OpenCV VideoCapture source (a
// device index "0", a device path "/dev/video0", a video file, a stream URL), stamped with the
// companion's clock when grabbed.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "vigil/core/time.h"
#include "vigil/frontend/klt_tracker.h"
#include "vigil/sensors/camera.h"
#include "vigil/vision_options/image_pipeline_options.h"

namespace vigil {

struct TimedImage {
  TimeNs t_ns = 0;   ///< capture time, companion clock
  cv::Mat grey;      ///< CV_8UC1
  std::string what;  ///< the file or source, for messages
};

struct LiveImageStats {
  std::uint64_t images = 0;        ///< handed out
  std::uint64_t unreadable = 0;    ///< files that would not decode, or grabs that failed
  std::uint64_t misnamed = 0;      ///< files whose name is not a time stamp: ignored
  std::uint64_t out_of_order = 0;  ///< stamps not after the previous image's: ignored
  std::string last_problem;
};

class LiveImageSource {
 public:
  virtual ~LiveImageSource() = default;
  /// The next image, waiting at most `timeout_ms`; none on timeout or at the end (ended()).
  virtual std::optional<TimedImage> Next(int timeout_ms) = 0;
  /// A video file has ended (a folder or a device never ends).
  virtual bool ended() const = 0;
  virtual const LiveImageStats& stats() const = 0;
};

/// A folder when `source` is a directory, else a VideoCapture source. Throws InputError when it
/// cannot be opened.
std::unique_ptr<LiveImageSource> OpenLiveImageSource(const std::string& source);

/// The KLT front end over a live image stream, with the gyro rotation prior from the IMU samples
/// given to AddImu (from any thread; the last two seconds are kept).
class LiveTracker {
 public:
  /// Throws InputError for invalid options.
  LiveTracker(const ImagePipelineOptions& options, const CameraOptions& camera);
  void AddImu(const ImuSample& imu);
  /// Tracks one image stamped `t_ns` in the autopilot's clock. The gyro prior wants the IMU up
  /// to the image's time, which may still be on its way (the camera and the autopilot's link are
  /// separate paths): it waits for it up to `imu_wait_ms`, then uses what has come. Throws
  /// InputError for an image of the wrong size or type (naming `what`).
  CameraFrame Track(TimeNs t_ns, const cv::Mat& grey, const std::string& what,
                    int imu_wait_ms = 50);
  /// Images tracked before the IMU had reached their time (the prior was extrapolated).
  std::uint64_t imu_behind() const { return imu_behind_.load(); }
  const TrackStats& stats() const { return klt_.stats(); }
  /// Front-end time of the frames so far, ms (mean, max).
  double frontend_ms_mean() const { return frames_ ? frontend_ms_sum_ / frames_ : 0.0; }
  double frontend_ms_max() const { return frontend_ms_max_; }
  std::uint64_t frames() const { return frames_.load(); }  ///< from any thread

 private:
  ImagePipelineOptions options_;
  Camera camera_;
  KltFrontEnd klt_;
  std::mutex imu_mutex_;
  std::condition_variable imu_cv_;
  std::deque<ImuSample> imu_;
  std::optional<TimeNs> last_t_ns_;
  std::atomic<std::uint64_t> frames_{0};
  std::atomic<std::uint64_t> imu_behind_{0};
  double frontend_ms_sum_ = 0.0, frontend_ms_max_ = 0.0;
};

}  // namespace vigil
