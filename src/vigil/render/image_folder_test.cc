#include "vigil/render/image_folder.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "vigil/core/random.h"
#include "vigil/io/camera_yaml.h"
#include "vigil/render/render_test_util.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;
using render_test::Contains;
using render_test::Exists;
using render_test::FreshDir;
using render_test::MessageOf;
using render_test::SharedData;
using render_test::WriteFile;

CameraOptions Calibration() {
  CameraOptions c;
  c.width = 64;
  c.height = 48;
  c.fx = 41.25;
  c.fy = 40.5;
  c.cx = 31.7;
  c.cy = 23.1;
  c.distortion = "radial-tangential";
  c.k1 = -0.2834081;
  c.k2 = 0.07395907;
  c.p1 = 0.00019359;
  c.p2 = 1.76187114e-05;
  c.phi_CB = Eigen::Vector3d(0.01, -0.02, -1.55);
  c.p_BC = Eigen::Vector3d(-0.0216401454975, -0.064676986768, 0.00981073058949);
  return c;
}

cv::Mat RandomImage(const CameraOptions& c, std::uint64_t seed) {
  cv::Mat image(c.height, c.width, CV_8U);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

void ExpectSameCalibration(const CameraOptions& a, const CameraOptions& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.fx, b.fx);
  EXPECT_EQ(a.fy, b.fy);
  EXPECT_EQ(a.cx, b.cx);
  EXPECT_EQ(a.cy, b.cy);
  EXPECT_EQ(a.distortion, b.distortion);
  EXPECT_EQ(a.k1, b.k1);
  EXPECT_EQ(a.k2, b.k2);
  EXPECT_EQ(a.k3, b.k3);
  EXPECT_EQ(a.k4, b.k4);
  EXPECT_EQ(a.p1, b.p1);
  EXPECT_EQ(a.p2, b.p2);
  EXPECT_LT((a.phi_CB - b.phi_CB).norm(), 1e-12)
      << a.phi_CB.transpose() << " vs " << b.phi_CB.transpose();
  EXPECT_EQ(a.p_BC, b.p_BC);
}

TEST(ImageFolder, WriteThenReadRoundTrips) {
  const std::string dir = FreshDir("roundtrip") + "/mav0/cam0";
  const CameraOptions camera = Calibration();
  const std::vector<TimeNs> times = {1403715273262142976, 1403715273312143104, 1403715273362142977};
  std::vector<cv::Mat> images;
  {
    ImageFolderWriter writer(dir, camera, 20.0);
    for (std::size_t i = 0; i < times.size(); ++i) {
      images.push_back(RandomImage(camera, 100 + i));
      writer.Write(times[i], images.back());
    }
    EXPECT_EQ(writer.frames(), 3u);
  }
  const ImageFolder folder(dir);
  ASSERT_EQ(folder.size(), 3u);
  ASSERT_TRUE(folder.camera().has_value());
  ExpectSameCalibration(*folder.camera(), camera);
  ExpectSameCalibration(ReadEurocCameraYaml(dir + "/sensor.yaml"), camera);
  for (std::size_t i = 0; i < times.size(); ++i) {
    EXPECT_EQ(folder.frame(i).t_ns, times[i]);
    EXPECT_EQ(folder.frame(i).path, dir + "/data/" + std::to_string(times[i]) + ".png");
    const cv::Mat back = folder.Load(i);
    ASSERT_EQ(back.type(), CV_8UC1);
    EXPECT_EQ(cv::norm(back, images[i], cv::NORM_INF), 0.0);
  }
}

TEST(ImageFolder, SensorYamlRoundTripsEveryDistortionModel) {
  const std::string dir = FreshDir("yaml_models");
  CameraOptions none;
  CameraOptions fisheye;
  fisheye.distortion = "equidistant";
  fisheye.k1 = 0.01;
  fisheye.k2 = -0.002;
  fisheye.k3 = 3e-4;
  fisheye.k4 = -1e-5;
  fisheye.phi_CB = Eigen::Vector3d(0.3, 2.9, -0.1);  // a large rotation (near π)
  for (const CameraOptions& c : {none, fisheye, Calibration()}) {
    WriteEurocCameraYaml(dir + "/sensor.yaml", c, 20.0);
    ExpectSameCalibration(ReadEurocCameraYaml(dir + "/sensor.yaml"), c);
  }
  CameraOptions k3 = Calibration();
  k3.k3 = 0.001;
  EXPECT_TRUE(Contains(MessageOf([&] { WriteEurocCameraYaml(dir + "/k3.yaml", k3, 20.0); }), "k3"));
}

TEST(ImageFolder, WriterRejectsWrongImagesAndTimestamps) {
  const std::string dir = FreshDir("writer_errors");
  const CameraOptions camera = Calibration();
  ImageFolderWriter writer(dir, camera, 20.0);
  writer.Write(100, RandomImage(camera, 1));
  EXPECT_TRUE(Contains(MessageOf([&] { writer.Write(100, RandomImage(camera, 2)); }), "100.png"));
  EXPECT_TRUE(
      Contains(MessageOf([&] { writer.Write(200, cv::Mat::zeros(10, 10, CV_8U)); }), "200.png"));
}

// A valid folder of 3 frames written by hand, for the error cases.
std::string HandFolder(const std::string& name, const std::string& csv) {
  std::string dir = FreshDir(name) + "/cam0";
  const CameraOptions camera = Calibration();
  fs::create_directories(dir + "/data");
  for (const char* t : {"100", "200", "300"}) {
    cv::imwrite(dir + "/data/" + t + ".png", RandomImage(camera, 5));
  }
  WriteEurocCameraYaml(dir + "/sensor.yaml", camera, 20.0);
  WriteFile(dir + "/data.csv", csv);
  return dir;
}

TEST(ImageFolder, ReaderErrorsNameTheFileAndLine) {
  // Missing folder and missing data.csv.
  EXPECT_TRUE(Contains(MessageOf([] { ImageFolder("/nonexistent/vigil/cam0"); }),
                       "/nonexistent/vigil/cam0"));
  const std::string no_csv = FreshDir("no_csv");
  EXPECT_TRUE(Contains(MessageOf([&] { ImageFolder{no_csv}; }), no_csv + "/data.csv"));
  // Malformed rows: a third column, a timestamp that is not an integer, an empty filename.
  const std::string header = "#timestamp [ns],filename\n";
  for (const auto& [row, needle] :
       std::vector<std::pair<std::string, std::string>>{{"300,300.png,extra\n", ":4"},
                                                        {"3e2,300.png\n", ":4"},
                                                        {"300,\n", ":4"},
                                                        {"300,../300.png\n", ":4"},
                                                        {"150,300.png\n", ":4"},
                                                        {"200,300.png\n", ":4"}}) {
    const std::string dir = HandFolder("bad_row", header + "100,100.png\n200,200.png\n" + row);
    const std::string message = MessageOf([&] { ImageFolder{dir}; });
    EXPECT_TRUE(Contains(message, dir + "/data.csv" + needle)) << row << " -> " << message;
  }
  // A good listing whose image is missing: Load names the png.
  const std::string dir =
      HandFolder("missing_png", header + "100,100.png\n200,200.png\n400,400.png\n");
  const ImageFolder folder(dir);
  ASSERT_EQ(folder.size(), 3u);
  EXPECT_EQ(folder.Load(1).cols, Calibration().width);
  EXPECT_TRUE(Contains(MessageOf([&] { folder.Load(2); }), dir + "/data/400.png"));
  // An unreadable image (not a png) and one whose size differs from sensor.yaml's resolution.
  WriteFile(dir + "/data/400.png", "not an image");
  EXPECT_TRUE(Contains(MessageOf([&] { folder.Load(2); }), dir + "/data/400.png"));
  // A BMP header declaring a width beyond OpenCV's limit: imread throws cv::Exception (found by
  // fuzz/image_fuzz.cc), which must reach the user as InputError naming the file.
  const unsigned char bmp[] = {'B', 'M', 70, 0, 0, 0, 0, 0, 0, 0,  54, 0, 0, 0, 40, 0,  0, 0, 2,
                               0,   64,  0,  2, 0, 0, 0, 1, 0, 24, 0,  0, 0, 0, 0,  16, 0, 0, 0};
  WriteFile(dir + "/data/400.png",
            std::string(reinterpret_cast<const char*>(bmp), sizeof(bmp)) + std::string(32, '\0'));
  EXPECT_TRUE(Contains(MessageOf([&] { folder.Load(2); }), dir + "/data/400.png"));
  cv::imwrite(dir + "/data/200.png", cv::Mat::zeros(48, 65, CV_8U));
  const std::string size_message = MessageOf([&] { folder.Load(1); });
  EXPECT_TRUE(Contains(size_message, dir + "/data/200.png")) << size_message;
  EXPECT_TRUE(Contains(size_message, "65x48")) << size_message;
  EXPECT_TRUE(Contains(size_message, "64x48")) << size_message;
}

TEST(ImageFolder, ReadsTheRealEurocCameraFolder) {
  const std::string dir = SharedData("euroc_v101_micro/mav0/cam0");
  if (!Exists(dir + "/data.csv")) GTEST_SKIP() << "shared data absent: " << dir;
  const ImageFolder folder(dir);
  ASSERT_EQ(folder.size(), 95u);
  EXPECT_EQ(folder.frame(0).t_ns, 1403715273262142976);
  ASSERT_TRUE(folder.camera().has_value());
  EXPECT_EQ(folder.camera()->width, 752);
  EXPECT_EQ(folder.camera()->height, 480);
  EXPECT_EQ(folder.camera()->distortion, "radial-tangential");
  for (const std::size_t i : {std::size_t{0}, std::size_t{47}, std::size_t{94}}) {
    const cv::Mat image = folder.Load(i);
    EXPECT_EQ(image.cols, 752);
    EXPECT_EQ(image.rows, 480);
    EXPECT_EQ(image.type(), CV_8UC1);
  }
  for (std::size_t i = 1; i < folder.size(); ++i) {
    const TimeNs dt = folder.frame(i).t_ns - folder.frame(i - 1).t_ns;
    EXPECT_NEAR(static_cast<double>(dt), 50e6, 1e6);  // 20 Hz
  }
}

}  // namespace
}  // namespace vigil
