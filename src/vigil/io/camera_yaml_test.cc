#include "vigil/io/camera_yaml.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "vigil/core/error.h"

namespace vigil {
namespace {

constexpr char kEurocCam0[] = VIGIL_SHARED_DATA_DIR "/euroc_v101_micro/mav0/cam0/sensor.yaml";

// A valid Kalibr-style file (the EuRoC layout) with one line replaced or removed.
std::string GoodYaml() {
  return "%YAML:1.0\n"
         "sensor_type: camera\n"
         "T_BS:\n"
         "  cols: 4\n"
         "  rows: 4\n"
         "  data: [0.0, -1.0, 0.0, 0.1,\n"
         "         1.0, 0.0, 0.0, 0.2,\n"
         "         0.0, 0.0, 1.0, 0.3,\n"
         "         0.0, 0.0, 0.0, 1.0]\n"
         "rate_hz: 20\n"
         "resolution: [640, 480]\n"
         "camera_model: pinhole\n"
         "intrinsics: [400.0, 401.0, 319.5, 239.5]\n"
         "distortion_model: radial-tangential\n"
         "distortion_coefficients: [-0.2, 0.05, 0.001, -0.002]\n";
}

std::string WriteTemp(const std::string& name, const std::string& text) {
  std::string path = ::testing::TempDir() + "/vigil_camera_yaml_" + name + ".yaml";
  std::ofstream(path) << text;
  return path;
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

// The InputError message names the file and the key.
void ExpectError(const std::string& name, const std::string& text, const std::string& key) {
  const std::string path = WriteTemp(name, text);
  try {
    ReadEurocCameraYaml(path);
    ADD_FAILURE() << name << ": no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(key), std::string::npos) << what;
  }
}

TEST(CameraYaml, ReadsEurocCam0) {
  if (!std::filesystem::exists(kEurocCam0)) {
    GTEST_SKIP() << "EuRoC snippet not found at " << kEurocCam0 << " (see shared/data/README.md)";
  }
  const CameraOptions o = ReadEurocCameraYaml(kEurocCam0);
  EXPECT_EQ(o.width, 752);
  EXPECT_EQ(o.height, 480);
  EXPECT_DOUBLE_EQ(o.fx, 458.654);
  EXPECT_DOUBLE_EQ(o.fy, 457.296);
  EXPECT_DOUBLE_EQ(o.cx, 367.215);
  EXPECT_DOUBLE_EQ(o.cy, 248.375);
  EXPECT_EQ(o.distortion, "radial-tangential");
  EXPECT_DOUBLE_EQ(o.k1, -0.28340811);
  EXPECT_DOUBLE_EQ(o.k2, 0.07395907);
  EXPECT_DOUBLE_EQ(o.p1, 0.00019359);
  EXPECT_DOUBLE_EQ(o.p2, 1.76187114e-05);
  EXPECT_EQ(o.k3, 0.0);
  EXPECT_EQ(o.k4, 0.0);
  EXPECT_LT((o.p_BC - Eigen::Vector3d(-0.0216401454975, -0.064676986768, 0.00981073058949)).norm(),
            1e-15);
  const Camera cam(o);
  Eigen::Matrix3d R_BS;
  R_BS << 0.0148655429818, -0.999880929698, 0.00414029679422, 0.999557249008, 0.0149672133247,
      0.025715529948, -0.0257744366974, 0.00375618835797, 0.999660727178;
  // R_CB = R_BSᵀ up to the file's rounding (the rotation is re-orthonormalised).
  EXPECT_LT((cam.R_CB() * R_BS - Eigen::Matrix3d::Identity()).norm(), 1e-8);
  // p_B = R_BS p_C + t_BS (the file's convention) inverts to p_C = R_CB (p_B - p_BC).
  const Eigen::Vector3d p_C(0.3, -0.2, 2.0);
  const Eigen::Vector3d p_B = R_BS * p_C + o.p_BC;
  EXPECT_LT((cam.R_CB() * (p_B - cam.p_BC()) - p_C).norm(), 1e-8);
}

TEST(CameraYaml, ReadsAValidFileAndItsExtrinsics) {
  const CameraOptions o = ReadEurocCameraYaml(WriteTemp("good", GoodYaml()));
  EXPECT_EQ(o.width, 640);
  EXPECT_DOUBLE_EQ(o.fy, 401.0);
  EXPECT_DOUBLE_EQ(o.p1, 0.001);
  EXPECT_DOUBLE_EQ(o.p2, -0.002);
  const Camera cam(o);
  Eigen::Matrix3d R_BS;
  R_BS << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_LT((cam.R_CB() - R_BS.transpose()).norm(), 1e-15);
  EXPECT_EQ(cam.p_BC(), Eigen::Vector3d(0.1, 0.2, 0.3));

  const CameraOptions e = ReadEurocCameraYaml(WriteTemp(
      "equidistant",
      Replace(GoodYaml(), "distortion_model: radial-tangential", "distortion_model: equidistant")));
  EXPECT_EQ(e.distortion, "equidistant");
  EXPECT_DOUBLE_EQ(e.k3, 0.001);
  EXPECT_DOUBLE_EQ(e.k4, -0.002);
  EXPECT_EQ(e.p1, 0.0);
}

TEST(CameraYaml, BadFilesNameFileAndKey) {
  ExpectError("missing_intrinsics",
              Replace(GoodYaml(), "intrinsics: [400.0, 401.0, 319.5, 239.5]\n", ""), "intrinsics");
  ExpectError("short_distortion",
              Replace(GoodYaml(), "[-0.2, 0.05, 0.001, -0.002]", "[-0.2, 0.05, 0.001]"),
              "distortion_coefficients");
  ExpectError("long_resolution", Replace(GoodYaml(), "[640, 480]", "[640, 480, 3]"), "resolution");
  ExpectError("short_T_BS", Replace(GoodYaml(), "0.0, 0.0, 0.0, 1.0]", "0.0, 0.0, 1.0]"),
              "T_BS.data");
  ExpectError("not_a_number", Replace(GoodYaml(), "401.0", "four-hundred"), "intrinsics[1]");
  ExpectError("model", Replace(GoodYaml(), "camera_model: pinhole", "camera_model: omni"),
              "camera_model");
  ExpectError("distortion_model", Replace(GoodYaml(), "radial-tangential", "plumb_bob_v2"),
              "distortion_model");
  ExpectError("not_rotation", Replace(GoodYaml(), "0.0, -1.0, 0.0, 0.1", "0.0, -1.1, 0.0, 0.1"),
              "T_BS.data");
  ExpectError("focal", Replace(GoodYaml(), "400.0, 401.0", "-400.0, 401.0"), "camera.fx");
  EXPECT_THROW(ReadEurocCameraYaml(::testing::TempDir() + "/no_such_camera.yaml"), InputError);
}

}  // namespace
}  // namespace vigil
