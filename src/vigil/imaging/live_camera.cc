#include "vigil/imaging/live_camera.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <poll.h>
#include <set>
#include <sys/inotify.h>
#include <unistd.h>
#include <vector>

#include "vigil/core/error.h"
#include "vigil/imaging/image_pipeline.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;

TimeNs SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// The time stamp of an image file "<digits>.<image extension>"; none otherwise.
std::optional<TimeNs> StampOf(const std::string& name) {
  if (name.empty() || name[0] == '.') return std::nullopt;
  const std::size_t dot = name.find('.');
  if (dot == std::string::npos || dot == 0) return std::nullopt;
  std::string ext = name.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  static const std::set<std::string> kImage = {"png", "jpg", "jpeg", "pgm", "bmp", "tif", "tiff"};
  if (!kImage.count(ext)) return std::nullopt;
  TimeNs t = 0;
  const auto [p, ec] = std::from_chars(name.data(), name.data() + dot, t);
  if (ec != std::errc() || p != name.data() + dot) return std::nullopt;
  return t;
}

class FolderSource final : public LiveImageSource {
 public:
  explicit FolderSource(const std::string& dir) : dir_(dir) {
    fd_ = ::inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
    if (fd_ < 0) throw InputError(dir + ": inotify: " + std::strerror(errno));
    if (::inotify_add_watch(fd_, dir.c_str(), IN_MOVED_TO | IN_CLOSE_WRITE) < 0) {
      const std::string msg = dir + ": cannot watch: " + std::strerror(errno);
      ::close(fd_);
      throw InputError(msg);
    }
  }
  ~FolderSource() override { ::close(fd_); }

  std::optional<TimedImage> Next(int timeout_ms) override {
    if (pending_.empty()) Wait(timeout_ms);
    while (!pending_.empty()) {
      const auto [t, name] = *pending_.begin();
      pending_.erase(pending_.begin());
      if (last_t_ && t <= *last_t_) {
        ++stats_.out_of_order;
        stats_.last_problem = name + ": not after the previous image";
        continue;
      }
      const std::string path = (fs::path(dir_) / name).string();
      cv::Mat grey = cv::imread(path, cv::IMREAD_GRAYSCALE);
      if (grey.empty()) {
        ++stats_.unreadable;
        stats_.last_problem = path + ": cannot decode";
        continue;
      }
      last_t_ = t;
      ++stats_.images;
      return TimedImage{t, std::move(grey), path};
    }
    return std::nullopt;
  }
  bool ended() const override { return false; }
  const LiveImageStats& stats() const override { return stats_; }

 private:
  void Wait(int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return;
    alignas(inotify_event) char buf[16384];
    for (;;) {
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) return;
      for (char* q = buf; q < buf + n;) {
        const auto* ev = reinterpret_cast<const inotify_event*>(q);
        if (ev->len > 0) {
          const std::string name(ev->name);
          if (const std::optional<TimeNs> t = StampOf(name)) {
            pending_.emplace(*t, name);
          } else if (name[0] != '.' && name != "sensor.yaml" && name != "data.csv") {
            ++stats_.misnamed;
            stats_.last_problem = name + ": not named <t_ns>.<image extension>";
          }
        }
        q += sizeof(inotify_event) + ev->len;
      }
    }
  }

  std::string dir_;
  int fd_ = -1;
  std::set<std::pair<TimeNs, std::string>> pending_;  // in time order
  std::optional<TimeNs> last_t_;
  LiveImageStats stats_;
};

class CaptureSource final : public LiveImageSource {
 public:
  explicit CaptureSource(const std::string& source) : what_(source) {
    int index = -1;
    const auto [p, ec] = std::from_chars(source.data(), source.data() + source.size(), index);
    const bool is_index = ec == std::errc() && p == source.data() + source.size();
    const bool opened = is_index ? cap_.open(index) : cap_.open(source);
    if (!opened || !cap_.isOpened()) {
      throw InputError("--camera " + source + ": not a folder and OpenCV cannot open it");
    }
    is_file_ = !is_index && fs::is_regular_file(source);
  }

  std::optional<TimedImage> Next(int timeout_ms) override {
    (void)timeout_ms;  // a grab blocks until the next image (the camera's rate)
    if (ended_) return std::nullopt;
    cv::Mat image;
    if (!cap_.read(image) || image.empty()) {
      if (is_file_) ended_ = true;
      ++stats_.unreadable;
      stats_.last_problem = what_ + ": no image";
      return std::nullopt;
    }
    const TimeNs t = SteadyNowNs();
    cv::Mat grey;
    if (image.channels() == 3) {
      cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);  // VideoCapture decodes to BGR
    } else {
      grey = image;
    }
    ++stats_.images;
    return TimedImage{t, grey, what_};
  }
  bool ended() const override { return ended_; }
  const LiveImageStats& stats() const override { return stats_; }

 private:
  std::string what_;
  cv::VideoCapture cap_;
  bool is_file_ = false, ended_ = false;
  LiveImageStats stats_;
};

}  // namespace

std::unique_ptr<LiveImageSource> OpenLiveImageSource(const std::string& source) {
  std::error_code ec;
  if (fs::is_directory(source, ec)) return std::make_unique<FolderSource>(source);
  return std::make_unique<CaptureSource>(source);
}

LiveTracker::LiveTracker(const ImagePipelineOptions& options, const CameraOptions& camera)
    : options_(options), camera_(camera), klt_(options.frontend, camera_) {
  options.Validate("images");
}

void LiveTracker::AddImu(const ImuSample& imu) {
  {
    std::lock_guard<std::mutex> lock(imu_mutex_);
    imu_.push_back(imu);
    while (!imu_.empty() && imu_.front().t_ns < imu.t_ns - 2'000'000'000) imu_.pop_front();
  }
  imu_cv_.notify_all();
}

CameraFrame LiveTracker::Track(TimeNs t_ns, const cv::Mat& grey, const std::string& what,
                               int imu_wait_ms) {
  std::optional<Eigen::Matrix3d> R_C1C0;
  if (options_.use_gyro_prior && last_t_ns_) {
    std::vector<ImuSample> span;
    {
      std::unique_lock<std::mutex> lock(imu_mutex_);
      const bool arrived = imu_cv_.wait_for(lock, std::chrono::milliseconds(imu_wait_ms), [&] {
        return !imu_.empty() && imu_.back().t_ns >= t_ns;
      });
      if (!arrived) ++imu_behind_;
      for (const ImuSample& s : imu_) {
        if (s.t_ns >= *last_t_ns_ - 50'000'000 && s.t_ns <= t_ns + 50'000'000) span.push_back(s);
      }
    }
    if (!span.empty()) R_C1C0 = CameraRotationPrior(span, camera_.R_CB(), *last_t_ns_, t_ns);
  }
  const auto start = std::chrono::steady_clock::now();
  CameraFrame frame;
  try {
    frame = klt_.Process(t_ns, grey, R_C1C0);
  } catch (const InputError& e) {
    throw InputError(what + ": " + e.what());
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ++frames_;
  frontend_ms_sum_ += ms;
  frontend_ms_max_ = std::max(frontend_ms_max_, ms);
  last_t_ns_ = t_ns;
  return frame;
}

}  // namespace vigil
