// EuRoC / ASL camera folders (mav0/cam0/): data/<t_ns>.png images, data.csv
// ("#timestamp [ns],filename") and sensor.yaml (Kalibr calibration: T_BS, resolution, pinhole
// intrinsics, distortion). A writer for rendered frames, whose sensor.yaml (WriteEurocCameraYaml,
// io/camera_yaml.h) reads back through ReadEurocCameraYaml, and a strict reader that lists the
// frames and loads one image at a time.
#pragma once

#include <cstddef>
#include <fstream>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/io/camera_yaml.h"
#include "vigil/sensors/camera.h"

namespace vigil {

/// Writes frames into a camera folder (e.g. <root>/mav0/cam0): creates data/, writes sensor.yaml
/// at construction and appends one data.csv row per Write.
class ImageFolderWriter {
 public:
  /// Throws InputError when the folder or its files cannot be created.
  ImageFolderWriter(const std::string& cam_dir, const CameraOptions& camera, double rate_hz);

  /// Writes data/<t_ns>.png (8-bit grey, camera size) and its data.csv row. Timestamps must
  /// increase strictly (InputError otherwise, and when the image cannot be written).
  void Write(TimeNs t_ns, const cv::Mat& image);

  std::size_t frames() const { return frames_; }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  CameraOptions camera_;
  std::ofstream csv_;
  std::size_t frames_ = 0;
  TimeNs last_t_ns_ = 0;
};

/// One listed frame of a camera folder.
struct ImageFrame {
  TimeNs t_ns = 0;
  std::string path;  ///< <cam_dir>/data/<filename>
};

/// Reader of a camera folder. The listing is strict (vigil::Table): a missing folder or data.csv,
/// a row that is not "<integer t_ns>,<filename>", an empty or path-like filename, or timestamps
/// that do not increase strictly throw InputError naming file:line. sensor.yaml is read when it
/// exists (its errors name the file and key) and then fixes the expected image size.
class ImageFolder {
 public:
  explicit ImageFolder(const std::string& cam_dir);

  std::size_t size() const { return frames_.size(); }
  const ImageFrame& frame(std::size_t i) const { return frames_.at(i); }
  const std::vector<ImageFrame>& frames() const { return frames_; }
  /// The calibration from sensor.yaml, when the folder has one.
  const std::optional<CameraOptions>& camera() const { return camera_; }
  const std::string& dir() const { return dir_; }

  /// Image i as 8-bit grey. Throws InputError naming the path when the file is missing or
  /// unreadable, or when its size differs from the calibration's resolution.
  cv::Mat Load(std::size_t i) const;

 private:
  std::string dir_;
  std::vector<ImageFrame> frames_;
  std::optional<CameraOptions> camera_;
};

}  // namespace vigil
