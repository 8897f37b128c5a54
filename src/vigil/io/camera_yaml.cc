#include "vigil/io/camera_yaml.h"

#include <Eigen/Core>
#include <Eigen/SVD>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <sstream>
#include <vector>
#include <yaml-cpp/yaml.h>

#include "vigil/core/error.h"
#include "vigil/core/so3.h"

namespace vigil {
namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& key, const std::string& what) {
  throw InputError(path + ": key '" + key + "': " + what);
}

// root[key]; `name` is how the key is reported (the full path for nested keys: "T_BS.data").
YAML::Node Require(const YAML::Node& root, const std::string& path, const std::string& key,
                   const std::string& name = {}) {
  const YAML::Node node = root[key];
  if (!node) Fail(path, name.empty() ? key : name, "missing");
  return node;
}

double Number(const YAML::Node& node, const std::string& path, const std::string& key) {
  double value = 0.0;
  try {
    value = node.as<double>();
  } catch (const YAML::Exception&) {
    Fail(path, key, "expected a number, got '" + (node.IsScalar() ? node.Scalar() : "?") + "'");
  }
  if (!std::isfinite(value)) Fail(path, key, "not finite");
  return value;
}

std::vector<double> NumberList(const YAML::Node& node, const std::string& path,
                               const std::string& key, std::size_t expected) {
  if (!node.IsSequence()) Fail(path, key, "expected a list");
  if (node.size() != expected) {
    Fail(path, key,
         "expected " + std::to_string(expected) + " numbers, got " + std::to_string(node.size()));
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < node.size(); ++i) {
    out.push_back(Number(node[i], path, key + "[" + std::to_string(i) + "]"));
  }
  return out;
}

std::string Text(const YAML::Node& node, const std::string& path, const std::string& key) {
  if (!node.IsScalar()) Fail(path, key, "expected a string");
  return node.Scalar();
}

std::string List(const std::vector<double>& values) {
  std::string out = "[";
  for (std::size_t i = 0; i < values.size(); ++i) {
    out += (i ? ", " : "") + fmt::format("{}", values[i]);  // shortest round-trip form
  }
  return out + "]";
}

}  // namespace

CameraOptions ReadEurocCameraYaml(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open camera calibration file");
  std::stringstream text;
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    // OpenCV's "%YAML:1.0" is not a valid YAML 1.2 directive for yaml-cpp.
    if (first && line.rfind("%YAML", 0) == 0) {
      text << "\n";  // keep yaml-cpp's line numbers equal to the file's
    } else {
      text << line << "\n";
    }
    first = false;
  }
  YAML::Node root;
  try {
    root = YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": YAML error: " + e.msg);
  }
  if (!root.IsMap()) throw InputError(path + ": expected a YAML map at the top level");

  CameraOptions o;
  const std::string model = Text(Require(root, path, "camera_model"), path, "camera_model");
  if (model != "pinhole") Fail(path, "camera_model", "unsupported model '" + model + "' (pinhole)");

  const std::vector<double> res =
      NumberList(Require(root, path, "resolution"), path, "resolution", 2);
  for (int i = 0; i < 2; ++i) {
    if (res[i] < 1.0 || res[i] != std::floor(res[i])) {
      Fail(path, "resolution", "expected positive integers");
    }
  }
  o.width = static_cast<int>(res[0]);
  o.height = static_cast<int>(res[1]);

  const std::vector<double> k =
      NumberList(Require(root, path, "intrinsics"), path, "intrinsics", 4);
  o.fx = k[0];
  o.fy = k[1];
  o.cx = k[2];
  o.cy = k[3];

  const std::string distortion =
      Text(Require(root, path, "distortion_model"), path, "distortion_model");
  const std::optional<DistortionModel> dm = ParseDistortionModel(distortion);
  if (!dm) {
    Fail(path, "distortion_model",
         "unsupported model '" + distortion + "' (radial-tangential | equidistant | none)");
  }
  o.distortion = distortion;
  if (*dm != DistortionModel::kNone) {
    const std::vector<double> d = NumberList(Require(root, path, "distortion_coefficients"), path,
                                             "distortion_coefficients", 4);
    if (*dm == DistortionModel::kRadialTangential) {  // Kalibr order k1, k2, p1, p2
      o.k1 = d[0];
      o.k2 = d[1];
      o.p1 = d[2];
      o.p2 = d[3];
    } else {  // equidistant: k1..k4
      o.k1 = d[0];
      o.k2 = d[1];
      o.k3 = d[2];
      o.k4 = d[3];
    }
  }

  const YAML::Node T_BS = Require(root, path, "T_BS");
  if (!T_BS.IsMap()) Fail(path, "T_BS", "expected a map with rows, cols, data");
  const std::vector<double> t =
      NumberList(Require(T_BS, path, "data", "T_BS.data"), path, "T_BS.data", 16);
  if (T_BS["rows"] && Number(T_BS["rows"], path, "T_BS.rows") != 4.0) {
    Fail(path, "T_BS.rows", "expected 4");
  }
  if (T_BS["cols"] && Number(T_BS["cols"], path, "T_BS.cols") != 4.0) {
    Fail(path, "T_BS.cols", "expected 4");
  }
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) T(r, c) = t[4 * r + c];  // row-major
  }
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
    Fail(path, "T_BS.data", "last row must be [0, 0, 0, 1]");
  }
  const Eigen::Matrix3d R_BS = T.topLeftCorner<3, 3>();
  if ((R_BS.transpose() * R_BS - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      R_BS.determinant() <= 0.0) {
    Fail(path, "T_BS.data", "rotation block is not a rotation (orthonormality error > 1e-6)");
  }
  // Project onto SO(3) (the file's 12 digits leave ~1e-9 of non-orthogonality) before the log.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R_BS, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d R_CB = (svd.matrixU() * svd.matrixV().transpose()).transpose();
  o.phi_CB = Log(R_CB);
  o.p_BC = T.topRightCorner<3, 1>();

  try {
    o.Validate("camera");
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  }
  return o;
}

void WriteEurocCameraYaml(const std::string& path, const CameraOptions& camera, double rate_hz) {
  camera.Validate("camera");
  const DistortionModel model = *ParseDistortionModel(camera.distortion);
  std::string name = "none";
  std::vector<double> coefficients = {0.0, 0.0, 0.0, 0.0};
  if (model == DistortionModel::kRadialTangential) {
    if (camera.k3 != 0.0) {
      throw InputError(path + ": camera.k3 = " + fmt::format("{}", camera.k3) +
                       ": the Kalibr radial-tangential model has no r⁶ coefficient (k3 must be 0)");
    }
    name = "radial-tangential";
    coefficients = {camera.k1, camera.k2, camera.p1, camera.p2};
  } else if (model == DistortionModel::kEquidistant) {
    name = "equidistant";
    coefficients = {camera.k1, camera.k2, camera.k3, camera.k4};
  }
  // T_BS maps sensor (camera) coordinates to body coordinates: R_BS = R_CBᵀ, t_BS = p_BC.
  const Eigen::Matrix3d R_BS = Exp(camera.phi_CB).transpose();
  std::vector<double> T;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      if (r == 3) {
        T.push_back(c == 3 ? 1.0 : 0.0);
      } else {
        T.push_back(c < 3 ? R_BS(r, c) : camera.p_BC[r]);
      }
    }
  }
  std::ofstream out(path);
  if (!out) throw InputError(path + ": cannot write the camera calibration file");
  out << "%YAML:1.0\n"
      << "sensor_type: camera\n"
      << "comment: vigil rendered camera\n"
      << "T_BS:\n  cols: 4\n  rows: 4\n  data: " << List(T) << "\n"
      << "rate_hz: " << fmt::format("{}", rate_hz) << "\n"
      << "resolution: [" << camera.width << ", " << camera.height << "]\n"
      << "camera_model: pinhole\n"
      << "intrinsics: " << List({camera.fx, camera.fy, camera.cx, camera.cy}) << "\n"
      << "distortion_model: " << name << "\n"
      << "distortion_coefficients: " << List(coefficients) << "\n";
  out.flush();
  if (!out) throw InputError(path + ": write error");
}

}  // namespace vigil
