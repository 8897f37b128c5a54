#include "vigil/render/image_folder.h"

#include <filesystem>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "vigil/core/error.h"
#include "vigil/io/camera_yaml.h"
#include "vigil/io/csv.h"

namespace vigil {
namespace fs = std::filesystem;
namespace {

std::string SizeText(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

}  // namespace

ImageFolderWriter::ImageFolderWriter(const std::string& cam_dir, const CameraOptions& camera,
                                     double rate_hz)
    : dir_(cam_dir), camera_(camera) {
  std::error_code ec;
  fs::create_directories(fs::path(cam_dir) / "data", ec);
  if (ec) throw InputError(cam_dir + ": cannot create the camera folder: " + ec.message());
  WriteEurocCameraYaml((fs::path(cam_dir) / "sensor.yaml").string(), camera, rate_hz);
  const std::string csv = (fs::path(cam_dir) / "data.csv").string();
  csv_.open(csv, std::ios::trunc);
  if (!csv_) throw InputError(csv + ": cannot write");
  csv_ << "#timestamp [ns],filename\n";
  csv_.flush();
}

void ImageFolderWriter::Write(TimeNs t_ns, const cv::Mat& image) {
  const std::string name = std::to_string(t_ns) + ".png";
  const std::string path = (fs::path(dir_) / "data" / name).string();
  if (frames_ > 0 && t_ns <= last_t_ns_) {
    throw InputError(path + ": timestamp " + std::to_string(t_ns) +
                     " does not follow the previous frame's " + std::to_string(last_t_ns_));
  }
  if (image.type() != CV_8UC1 || image.cols != camera_.width || image.rows != camera_.height) {
    throw InputError(path + ": expected an 8-bit grey " + SizeText(camera_.width, camera_.height) +
                     " image, got " + SizeText(image.cols, image.rows) + " of OpenCV type " +
                     std::to_string(image.type()));
  }
  if (!cv::imwrite(path, image, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
    throw InputError(path + ": cannot write the image");
  }
  csv_ << t_ns << "," << name << "\n";
  csv_.flush();
  if (!csv_) throw InputError(dir_ + "/data.csv: write error");
  last_t_ns_ = t_ns;
  ++frames_;
}

ImageFolder::ImageFolder(const std::string& cam_dir) : dir_(cam_dir) {
  if (!fs::is_directory(cam_dir)) throw InputError(cam_dir + ": camera folder not found");
  TableReadOptions csv_options;
  csv_options.expected_columns = 2;
  const Table table = Table::Read((fs::path(cam_dir) / "data.csv").string(), csv_options);
  std::vector<TimeNs> t_ns;
  t_ns.reserve(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    t_ns.push_back(table.Int64(r, 0));
    const std::string& name = table.Text(r, 1);
    if (name.empty() || name.find('/') != std::string::npos ||
        name.find('\\') != std::string::npos || name == "." || name == "..") {
      throw InputError(table.Where(r) + ": column 2: '" + name +
                       "' is not a file name inside data/");
    }
    frames_.push_back(ImageFrame{t_ns.back(), (fs::path(cam_dir) / "data" / name).string()});
  }
  RequireStrictlyIncreasing(table, t_ns);
  const fs::path data = fs::path(cam_dir) / "data";
  if (!fs::is_directory(data)) throw InputError(data.string() + ": image folder not found");
  const fs::path yaml = fs::path(cam_dir) / "sensor.yaml";
  if (fs::exists(yaml)) camera_ = ReadEurocCameraYaml(yaml.string());
}

cv::Mat ImageFolder::Load(std::size_t i) const {
  VIGIL_CHECK(i < frames_.size(), "ImageFolder::Load: frame index out of range");
  const std::string& path = frames_[i].path;
  if (!fs::is_regular_file(path)) throw InputError(path + ": image file not found");
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    // OpenCV asserts on some corrupt headers (e.g. a BMP declaring a width beyond its limit)
    // instead of returning an empty image; found by fuzz/image_fuzz.cc.
    throw InputError(path + ": cannot decode the image (" + e.err + ")");
  }
  if (image.empty()) throw InputError(path + ": cannot read the image");
  if (camera_ && (image.cols != camera_->width || image.rows != camera_->height)) {
    throw InputError(path + ": image is " + SizeText(image.cols, image.rows) +
                     ", the calibration (" + (fs::path(dir_) / "sensor.yaml").string() + ") says " +
                     SizeText(camera_->width, camera_->height));
  }
  return image;
}

}  // namespace vigil
