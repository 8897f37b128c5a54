#include "vigil/io/euroc.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <set>
#include <sstream>
#include <type_traits>
#include <yaml-cpp/yaml.h>

#include "vigil/core/error.h"
#include "vigil/io/camera_yaml.h"
#include "vigil/io/csv.h"
#include "vigil/io/geodetic_gps_csv.h"
#include "vigil/io/io_util.h"
#include "vigil/io/trajectory_io.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;
using io_detail::Num;

constexpr int kGpsColumns = 7;
constexpr int kGpsVelocityColumns = 13;
constexpr int kFeatureColumns = 4;            // t, id, u, v: xn recomputed through the camera
constexpr int kFeatureNormalisedColumns = 6;  // ..., x_n, y_n as written

/// imu0/data.csv. A sample whose six values equal the previous sample's exactly (a logger that
/// recorded a stale sample again, with the same or a later stamp) is dropped and its stamp
/// appended to `repeats`: fusing it would count one measurement twice. A repeated stamp with
/// different values is an error.
std::vector<ImuSample> ReadImu(const std::string& path, std::vector<TimeNs>* repeats) {
  const Table table = Table::Read(path, {Separator::kComma, 7});
  std::vector<ImuSample> imu;
  imu.reserve(table.rows());
  std::vector<std::size_t> rows;  // the table row of each kept sample, for messages
  rows.reserve(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    ImuSample s;
    s.t_ns = table.Int64(r, 0);
    s.w_B = {table.Double(r, 1), table.Double(r, 2), table.Double(r, 3)};
    s.a_B = {table.Double(r, 4), table.Double(r, 5), table.Double(r, 6)};
    if (!imu.empty() && s.t_ns >= imu.back().t_ns && s.w_B == imu.back().w_B &&
        s.a_B == imu.back().a_B) {
      repeats->push_back(s.t_ns);
      continue;
    }
    imu.push_back(s);
    rows.push_back(r);
  }
  for (std::size_t k = 1; k < imu.size(); ++k) {
    if (imu[k].t_ns <= imu[k - 1].t_ns) {
      throw InputError(table.Where(rows[k]) + ": timestamp " + std::to_string(imu[k].t_ns) +
                       (imu[k].t_ns == imu[k - 1].t_ns ? " duplicates" : " goes back from") +
                       " the previous row's (line " + std::to_string(table.line(rows[k - 1])) +
                       ")");
    }
  }
  return imu;
}

double Sigma(const Table& table, std::size_t r, int c) {
  const double sigma = table.Double(r, c);
  if (sigma < 0.0) {
    throw InputError(table.Where(r) + ": column " + std::to_string(c + 1) + ": sigma " +
                     Num(sigma) + " is negative");
  }
  return sigma;
}

std::vector<GpsFix> ReadGps(const std::string& path) {
  const Table table = Table::Read(path, {Separator::kComma, -1});
  if (table.columns() != kGpsColumns && table.columns() != kGpsVelocityColumns) {
    throw InputError(table.Where(0) +
                     ": gps0/data.csv needs 7 columns (t, p_N, sigma) or 13 "
                     "(with v_N and sigma_v), found " +
                     std::to_string(table.columns()));
  }
  std::vector<GpsFix> gps(table.rows());
  std::vector<TimeNs> t_ns(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    GpsFix& f = gps[r];
    f.t_ns = t_ns[r] = table.Int64(r, 0);
    f.p_N = {table.Double(r, 1), table.Double(r, 2), table.Double(r, 3)};
    const Eigen::Vector3d sigma_p(Sigma(table, r, 4), Sigma(table, r, 5), Sigma(table, r, 6));
    f.R_p = sigma_p.cwiseAbs2().asDiagonal();
    if (table.columns() == kGpsVelocityColumns) {
      int empty = 0;
      for (int c = kGpsColumns; c < kGpsVelocityColumns; ++c) empty += table.Text(r, c).empty();
      if (empty == kGpsVelocityColumns - kGpsColumns) continue;  // this fix has no velocity
      if (empty != 0) {
        throw InputError(table.Where(r) +
                         ": velocity columns 8-13 must be all present or all empty");
      }
      f.v_N = Eigen::Vector3d(table.Double(r, 7), table.Double(r, 8), table.Double(r, 9));
      const Eigen::Vector3d sigma_v(Sigma(table, r, 10), Sigma(table, r, 11), Sigma(table, r, 12));
      f.R_v = sigma_v.cwiseAbs2().asDiagonal();
    }
  }
  RequireStrictlyIncreasing(table, t_ns);
  return gps;
}

// ICAO standard atmosphere, troposphere (below 11 km): sea-level pressure and temperature, lapse
// rate, and the exponent R·L/g₀ of p/p₀ (R = 287.05287 J/(kg·K), g₀ = 9.80665 m/s²).
constexpr double kSeaLevelPressureKpa = 101.325;
constexpr double kSeaLevelTemperatureK = 288.15;
constexpr double kLapseRateKpm = 0.0065;
constexpr double kPressureExponent = 287.05287 * kLapseRateKpm / 9.80665;
// Static pressures the troposphere formula covers: 11 km (the tropopause) down to ~ -1.45 km. A
// value outside is not a barometer in kPa (hPa, Pa, or a swapped column).
constexpr double kMinStaticPressureKpa = 22.632;
constexpr double kMaxStaticPressureKpa = 120.0;

/// Pressure altitude (m, up) of a static pressure in the standard atmosphere.
double PressureAltitudeM(double static_pressure_kpa) {
  return kSeaLevelTemperatureK / kLapseRateKpm *
         (1.0 - std::pow(static_pressure_kpa / kSeaLevelPressureKpa, kPressureExponent));
}

/// Its inverse: the static pressure (kPa) of a pressure altitude.
double StaticPressureKpa(double pressure_altitude_m) {
  return kSeaLevelPressureKpa *
         std::pow(1.0 - kLapseRateKpm * pressure_altitude_m / kSeaLevelTemperatureK,
                  1.0 / kPressureExponent);
}

/// baro0/data.csv: t, static pressure [kPa], pressure altitude [m]. pressure_altitude_m is the
/// standard-atmosphere altitude of the static pressure, not the file's altitude column: loggers
/// re-zero that column on the field (the UMN Thor log does 4 s after its start), which would be a
/// step in the measurement. When the column departs from the computed altitude by more than
/// 1 m + 1 %, `notes` says where.
std::vector<BaroSample> ReadBaro(const std::string& path, std::vector<std::string>* notes) {
  const Table table = Table::Read(path, {Separator::kComma, 3});
  std::vector<BaroSample> baro(table.rows());
  std::vector<TimeNs> t_ns(table.rows());
  std::optional<std::size_t> first_departure;
  double max_departure_m = 0.0;
  for (std::size_t r = 0; r < table.rows(); ++r) {
    BaroSample& s = baro[r];
    s.t_ns = t_ns[r] = table.Int64(r, 0);
    const double p_kpa = table.Double(r, 1);
    if (p_kpa < kMinStaticPressureKpa || p_kpa > kMaxStaticPressureKpa) {
      throw InputError(table.Where(r) + ": column 2: static pressure " + Num(p_kpa) +
                       " kPa is outside the standard troposphere (" + Num(kMinStaticPressureKpa) +
                       " to " + Num(kMaxStaticPressureKpa) + " kPa); is it in kPa?");
    }
    s.static_pressure_kpa = p_kpa;
    s.pressure_altitude_m = PressureAltitudeM(p_kpa);
    const double departure_m = std::abs(table.Double(r, 2) - s.pressure_altitude_m);
    if (departure_m > 1.0 + 0.01 * std::abs(s.pressure_altitude_m)) {
      if (!first_departure) first_departure = r;
      max_departure_m = std::max(max_departure_m, departure_m);
    }
  }
  RequireStrictlyIncreasing(table, t_ns);
  if (first_departure) {
    notes->push_back(fmt::format(
        "{}: pressure altitude column departs from the standard-atmosphere altitude of the static "
        "pressure (by up to {:.1f} m; re-zeroed or offset); pressure altitude computed from the "
        "static pressure",
        table.Where(*first_departure), max_departure_m));
  }
  return baro;
}

/// airspeed0/data.csv: t, indicated airspeed [m/s], dynamic pressure [kPa] (checked, not kept).
/// Negative airspeeds (a pitot's offset at rest) are kept as read.
std::vector<AirspeedSample> ReadAirspeed(const std::string& path) {
  const Table table = Table::Read(path, {Separator::kComma, 3});
  std::vector<AirspeedSample> airspeed(table.rows());
  std::vector<TimeNs> t_ns(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    AirspeedSample& s = airspeed[r];
    s.t_ns = t_ns[r] = table.Int64(r, 0);
    s.indicated_mps = table.Double(r, 1);
    static_cast<void>(table.Double(r, 2));  // dynamic pressure: checked like every field, unused
  }
  RequireStrictlyIncreasing(table, t_ns);
  return airspeed;
}

/// mag0/data.csv: t, h_x, h_y, h_z in the body frame B, in the file's units, uncalibrated.
std::vector<MagSample> ReadMag(const std::string& path) {
  const Table table = Table::Read(path, {Separator::kComma, 4});
  std::vector<MagSample> mag(table.rows());
  std::vector<TimeNs> t_ns(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    MagSample& s = mag[r];
    s.t_ns = t_ns[r] = table.Int64(r, 0);
    s.m_B = {table.Double(r, 1), table.Double(r, 2), table.Double(r, 3)};
  }
  RequireStrictlyIncreasing(table, t_ns);
  return mag;
}

/// cam0/features.csv: one row per observation, frames in time order; a row "t,,,[,,]" is a frame
/// without features. Observations of one frame must have distinct ids.
std::vector<CameraFrame> ReadFeatures(const std::string& path, const Camera& camera) {
  const Table table = Table::Read(path, {Separator::kComma, -1});
  if (table.rows() > 0 && table.columns() != kFeatureColumns &&
      table.columns() != kFeatureNormalisedColumns) {
    throw InputError(table.Where(0) +
                     ": features.csv needs 4 columns (t, id, u, v) or 6 (with "
                     "x_n, y_n), found " +
                     std::to_string(table.columns()));
  }
  std::vector<CameraFrame> frames;
  for (std::size_t r = 0; r < table.rows(); ++r) {
    const TimeNs t_ns = table.Int64(r, 0);
    if (frames.empty() || frames.back().t_ns != t_ns) {
      if (!frames.empty() && t_ns < frames.back().t_ns) {
        throw InputError(table.Where(r) + ": timestamp " + std::to_string(t_ns) +
                         " goes back in time (rows must be grouped by frame in time order)");
      }
      frames.push_back(CameraFrame{t_ns, {}});
    }
    int empty = 0;
    for (int c = 1; c < table.columns(); ++c) empty += table.Text(r, c).empty();
    if (empty == table.columns() - 1) {
      if (!frames.back().features.empty()) {
        throw InputError(table.Where(r) + ": an empty-frame row in a frame with features");
      }
      continue;
    }
    if (empty != 0) {
      throw InputError(table.Where(r) + ": columns 2-" + std::to_string(table.columns()) +
                       " must be all present (or all empty: a frame without features)");
    }
    const std::int64_t id = table.Int64(r, 1);
    if (id < 0) {
      throw InputError(table.Where(r) + ": column 2: id " + std::to_string(id) + " is negative");
    }
    FeatureObservation obs;
    obs.id = static_cast<std::uint64_t>(id);
    obs.uv = {table.Double(r, 2), table.Double(r, 3)};
    if (table.columns() == kFeatureNormalisedColumns) {
      obs.xn = {table.Double(r, 4), table.Double(r, 5)};
    } else {
      bool converged = false;
      obs.xn = camera.Unproject(obs.uv, &converged).head<2>();
      if (!converged) {
        throw InputError(table.Where(r) + ": pixel (" + Num(obs.uv.x()) + ", " + Num(obs.uv.y()) +
                         ") cannot be undistorted through the calibration");
      }
    }
    for (const FeatureObservation& other : frames.back().features) {
      if (other.id == obs.id) {
        throw InputError(table.Where(r) + ": id " + std::to_string(id) +
                         " appears twice in the frame at " + std::to_string(t_ns) + " ns");
      }
    }
    frames.back().features.push_back(obs);
  }
  return frames;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// Loads a YAML file; blanks a leading OpenCV "%YAML:1.0" directive, which yaml-cpp rejects,
/// keeping the line numbers.
YAML::Node LoadYaml(const std::string& path) {
  std::string text = ReadText(path);
  if (text.rfind("%YAML:", 0) == 0) text.replace(0, text.find('\n'), "");
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": invalid YAML: " + e.msg);
  }
}

double YamlNumber(const YAML::Node& node, const std::string& path, const std::string& key) {
  double value = 0.0;
  const std::string s = node.IsScalar() ? node.Scalar() : "";
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(value)) {
    throw InputError(path + ":" + std::to_string(node.Mark().line + 1) + ": " + key +
                     ": expected a finite number");
  }
  return value;
}

bool YamlBool(const YAML::Node& node, const std::string& path, const std::string& key) {
  const std::string s = node.IsScalar() ? node.Scalar() : "";
  if (s == "true") return true;
  if (s == "false") return false;
  throw InputError(path + ":" + std::to_string(node.Mark().line + 1) + ": " + key +
                   ": expected true or false, got '" + s + "'");
}

/// Noise densities from an EuRoC imu0/sensor.yaml; none when the file states none of them.
std::optional<ImuNoise> ReadImuNoise(const std::string& path) {
  const YAML::Node root = LoadYaml(path);
  if (!root.IsMap()) throw InputError(path + ": expected a YAML mapping");
  ImuNoise noise;
  const std::pair<const char*, double*> keys[] = {
      {"gyroscope_noise_density", &noise.gyro_noise_density},
      {"gyroscope_random_walk", &noise.gyro_random_walk},
      {"accelerometer_noise_density", &noise.accel_noise_density},
      {"accelerometer_random_walk", &noise.accel_random_walk}};
  int found = 0;
  for (const auto& [key, field] : keys) found += static_cast<bool>(root[key]);
  if (found == 0) return std::nullopt;
  for (const auto& [key, field] : keys) {
    const YAML::Node node = root[key];
    if (!node) throw InputError(path + ": missing key '" + std::string(key) + "'");
    *field = YamlNumber(node, path, key);
    if (*field < 0.0) {
      throw InputError(path + ":" + std::to_string(node.Mark().line + 1) + ": " + key +
                       ": must be >= 0");
    }
  }
  return noise;
}

/// What vigil.yaml states beyond the Dataset fields it sets directly.
struct VigilYamlFacts {
  bool found = false;
  bool g_N = false;  ///< it states g_N
};

/// name, g_N, pixel_sigma_px and origin from vigil.yaml (strict: other keys are errors).
VigilYamlFacts ReadVigilYaml(const std::string& path, Dataset& dataset) {
  VigilYamlFacts facts;
  facts.found = true;
  const YAML::Node root = LoadYaml(path);
  if (root.IsNull()) return facts;
  if (!root.IsMap()) throw InputError(path + ": expected a YAML mapping");
  for (const auto& kv : root) {
    const std::string key = kv.first.Scalar();
    const std::string at = path + ":" + std::to_string(kv.first.Mark().line + 1);
    if (key == "name") {
      if (!kv.second.IsScalar()) throw InputError(at + ": name: expected a string");
      dataset.name = kv.second.Scalar();
    } else if (key == "g_N") {
      if (!kv.second.IsSequence() || kv.second.size() != 3) {
        throw InputError(at + ": g_N: expected a sequence of 3 numbers");
      }
      for (std::size_t i = 0; i < 3; ++i) {
        dataset.g_N[static_cast<int>(i)] =
            YamlNumber(kv.second[i], path, "g_N[" + std::to_string(i) + "]");
      }
      facts.g_N = true;
    } else if (key == "origin") {
      if (!kv.second.IsSequence() || kv.second.size() != 3) {
        throw InputError(at + ": origin: expected [latitude deg, longitude deg, height m]");
      }
      const GeodeticPoint o{YamlNumber(kv.second[0], path, "origin[0] (latitude)"),
                            YamlNumber(kv.second[1], path, "origin[1] (longitude)"),
                            YamlNumber(kv.second[2], path, "origin[2] (height)")};
      const std::string why = ValidateGeodeticPoint(o);
      if (!why.empty()) throw InputError(at + ": origin: " + why);
      dataset.geo_origin = o;
    } else if (key == "pixel_sigma_px") {
      dataset.pixel_sigma_px = YamlNumber(kv.second, path, key);
      if (dataset.pixel_sigma_px <= 0.0) throw InputError(at + ": pixel_sigma_px: must be > 0");
    } else {
      throw InputError(at + ": unknown key '" + key +
                       "' (known keys: name, g_N, pixel_sigma_px, origin)");
    }
  }
  return facts;
}

Eigen::Quaterniond QuaternionBnFromEuler(double roll, double pitch, double yaw) {
  // R_NB = Rz(yaw) Ry(pitch) Rx(roll) (aerospace 3-2-1); q_BN is its inverse.
  const Eigen::Quaterniond q_NB = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  return q_NB.conjugate().normalized();
}

/// onboard_ekf0/data.csv: a recorded navigation solution, geodetic, with NED velocity, 3-2-1
/// Euler angles (rad) and biases, rotated into N for comparison.
std::vector<TruthSample> ReadOnboardSolution(const std::string& path, const LocalFrame& frame) {
  const Table table = Table::Read(path, {Separator::kComma, 16});
  std::vector<TruthSample> out(table.rows());
  std::vector<TimeNs> t_ns(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    TruthSample& s = out[r];
    s.t_ns = t_ns[r] = table.Int64(r, 0);
    const GeodeticPoint p{table.Double(r, 1), table.Double(r, 2), table.Double(r, 3)};
    const std::string why = ValidateGeodeticPoint(p);
    if (!why.empty()) throw InputError(table.Where(r) + ": " + why);
    const Eigen::Matrix3d R_NL = frame.R_NL(p);
    s.p_NB = frame.ToNed(p);
    s.v_N = R_NL * Eigen::Vector3d(table.Double(r, 4), table.Double(r, 5), table.Double(r, 6));
    const Eigen::Quaterniond q_BL =
        QuaternionBnFromEuler(table.Double(r, 7), table.Double(r, 8), table.Double(r, 9));
    s.q_BN = (q_BL * Eigen::Quaterniond(R_NL.transpose())).normalized();
    s.beta_w = {table.Double(r, 10), table.Double(r, 11), table.Double(r, 12)};
    s.beta_a = {table.Double(r, 13), table.Double(r, 14), table.Double(r, 15)};
  }
  RequireStrictlyIncreasing(table, t_ns);
  return out;
}

void RemoveIfPresent(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
  if (ec) throw InputError(p.string() + ": cannot remove stale file: " + ec.message());
}

bool IsDiagonal(const Eigen::Matrix3d& M) {
  return (M - Eigen::Matrix3d(M.diagonal().asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
}

}  // namespace

Dataset ReadAslDataset(const std::string& dir) { return ReadAslDataset(dir, DatasetOptions{}); }

Dataset ReadAslDataset(const std::string& dir, const DatasetOptions& options) {
  options.Validate("dataset");
  const fs::path given(dir);
  std::error_code ec;
  if (!fs::is_directory(given, ec)) throw InputError(dir + ": no such folder");
  // The dataset folder holds mav0/; the caller may also name mav0/ itself.
  fs::path folder = fs::absolute(given, ec).lexically_normal();
  if (!folder.has_filename()) folder = folder.parent_path();  // a trailing '/'
  fs::path mav0 = given / "mav0";
  if (!fs::is_directory(mav0, ec)) {
    mav0 = given;
    folder = folder.parent_path();
  }
  const fs::path imu_csv = mav0 / "imu0" / "data.csv";
  if (!fs::is_regular_file(imu_csv, ec)) {
    throw InputError(imu_csv.string() + ": missing (is " + dir + " an ASL/EuRoC dataset folder?)");
  }

  Dataset dataset;
  dataset.g_N = Eigen::Vector3d(0.0, 0.0, -9.81);  // EuRoC's world frame is z-up
  dataset.name = folder.filename().string();
  const fs::path vigil_yaml = mav0 / "vigil.yaml";
  VigilYamlFacts facts;
  if (fs::is_regular_file(vigil_yaml, ec)) facts = ReadVigilYaml(vigil_yaml.string(), dataset);
  dataset.imu = ReadImu(imu_csv.string(), &dataset.imu_repeats_dropped);
  if (!dataset.imu_repeats_dropped.empty()) {
    dataset.notes.push_back(imu_csv.string() + ": dropped " +
                            std::to_string(dataset.imu_repeats_dropped.size()) +
                            " sample(s) repeating the previous one exactly");
  }
  const fs::path sensor_yaml = mav0 / "imu0" / "sensor.yaml";
  if (fs::is_regular_file(sensor_yaml, ec)) dataset.imu_noise = ReadImuNoise(sensor_yaml.string());
  if (!dataset.imu_noise && !facts.found) {
    // A recorded log that states no noise (no sensor.yaml, not written by vigil).
    dataset.imu_noise = options.imu_noise;
    dataset.notes.push_back(sensor_yaml.string() +
                            ": missing; IMU noise from dataset.imu_noise (MEMS defaults)");
  }
  const fs::path gps_csv = mav0 / "gps0" / "data.csv";
  if (fs::is_regular_file(gps_csv, ec)) {
    if (IsGeodeticGpsCsv(gps_csv.string())) {
      GeodeticGpsLog log = ReadGeodeticGpsCsv(gps_csv.string(), options.gps);
      // N is the NED tangent frame at the stated origin, else at the first fix.
      if (!dataset.geo_origin) dataset.geo_origin = log.fixes.front().position;
      const LocalFrame frame(*dataset.geo_origin);
      dataset.gps.reserve(log.fixes.size());
      for (const GeodeticFix& f : log.fixes) dataset.gps.push_back(frame.ToLocal(f));
      dataset.gps_attacked = std::move(log.attacked);
      if (!facts.g_N) {
        dataset.g_N = Eigen::Vector3d(0.0, 0.0, NormalGravityMagnitude(*dataset.geo_origin));
      }
      if (!log.has_accuracy) {
        dataset.notes.push_back(gps_csv.string() +
                                ": no accuracy columns; sigma from dataset.gps (defaults)");
      }
    } else {
      dataset.gps = ReadGps(gps_csv.string());
    }
  }
  const fs::path onboard_csv = mav0 / "onboard_ekf0" / "data.csv";
  if (fs::is_regular_file(onboard_csv, ec)) {
    if (!dataset.geo_origin) {
      throw InputError(onboard_csv.string() +
                       ": a geodetic solution needs a geodetic origin "
                       "(a geodetic gps0/data.csv or origin in vigil.yaml)");
    }
    dataset.onboard = ReadOnboardSolution(onboard_csv.string(), LocalFrame(*dataset.geo_origin));
  }
  const fs::path truth_csv = mav0 / "state_groundtruth_estimate0" / "data.csv";
  if (fs::is_regular_file(truth_csv, ec)) dataset.truth = ReadEurocGroundTruth(truth_csv.string());
  const fs::path baro_csv = mav0 / "baro0" / "data.csv";
  if (fs::is_regular_file(baro_csv, ec)) dataset.baro = ReadBaro(baro_csv.string(), &dataset.notes);
  const fs::path airspeed_csv = mav0 / "airspeed0" / "data.csv";
  if (fs::is_regular_file(airspeed_csv, ec)) dataset.airspeed = ReadAirspeed(airspeed_csv.string());
  const fs::path mag_csv = mav0 / "mag0" / "data.csv";
  if (fs::is_regular_file(mag_csv, ec)) {
    dataset.mag = ReadMag(mag_csv.string());
    const Eigen::Matrix3d R = SignedAxes(options.mag_axes, "dataset.mag_axes");
    dataset.mag_axes_stated =
        !R.isIdentity() || fs::is_regular_file(mav0 / "mag0" / "sensor.yaml", ec);
    if (!R.isIdentity()) {
      for (MagSample& m : dataset.mag) m.m_B = R * m.m_B;
      dataset.notes.push_back(mag_csv.string() + ": axes taken as the body's " + options.mag_axes +
                              " (dataset.mag_axes)");
    }
  }
  // vigil-specific sensor.yaml keys: what the writer knew of the sensors (the declination at the
  // flight, the stated noise).
  const auto stated = [&](const char* folder, const char* key, auto* out) {
    const fs::path yaml = mav0 / folder / "sensor.yaml";
    if (!fs::is_regular_file(yaml, ec)) return;
    const YAML::Node root = LoadYaml(yaml.string());
    if (!root.IsMap()) throw InputError(yaml.string() + ": expected a YAML mapping");
    if (!root[key]) return;
    if constexpr (std::is_same_v<std::remove_pointer_t<decltype(out)>, std::optional<bool>>) {
      *out = YamlBool(root[key], yaml.string(), key);
    } else {
      *out = YamlNumber(root[key], yaml.string(), key);
    }
  };
  stated("mag0", "declination_deg", &dataset.mag_declination_deg);
  stated("mag0", "sigma_relative", &dataset.mag_sigma_relative);
  stated("baro0", "sigma_m", &dataset.baro_sigma_m);
  stated("airspeed0", "sigma_mps", &dataset.airspeed_sigma_mps);
  stated("airspeed0", "zero_sideslip", &dataset.zero_sideslip);
  // Sensor folders this reader does not use (yet): say so instead of ignoring them silently.
  static const std::set<std::string> kUsed = {
      "imu0",  "gps0",      "cam0", "onboard_ekf0",
      "baro0", "airspeed0", "mag0", "state_groundtruth_estimate0"};
  std::vector<std::string> unused;
  for (const fs::directory_entry& e : fs::directory_iterator(mav0, ec)) {
    if (e.is_directory() && !kUsed.count(e.path().filename().string())) {
      unused.push_back(e.path().filename().string());
    }
  }
  std::sort(unused.begin(), unused.end());
  for (const std::string& u : unused) {
    dataset.notes.push_back((mav0 / u).string() + ": not used (no update for this sensor yet)");
  }
  const fs::path cam_yaml = mav0 / "cam0" / "sensor.yaml";
  const fs::path features_csv = mav0 / "cam0" / "features.csv";
  if (fs::is_regular_file(cam_yaml, ec)) dataset.camera = ReadEurocCameraYaml(cam_yaml.string());
  if (fs::is_regular_file(features_csv, ec)) {
    if (!dataset.camera) {
      throw InputError(features_csv.string() + ": features without a calibration (" +
                       cam_yaml.string() + " is missing)");
    }
    dataset.frames = ReadFeatures(features_csv.string(), Camera(*dataset.camera));
  }
  return dataset;
}

void WriteAslDataset(const Dataset& dataset, const std::string& dir) {
  const fs::path mav0 = fs::path(dir) / "mav0";
  for (const GpsFix& f : dataset.gps) {
    if (dataset.geo_origin) break;  // geodetic file: WriteGeodeticGpsCsv checks the covariances
    if (!IsDiagonal(f.R_p) || (f.v_N && !IsDiagonal(f.R_v))) {
      throw InputError(dir + ": GPS fix at t_ns " + std::to_string(f.t_ns) +
                       " has a non-diagonal covariance; gps0/data.csv stores per-axis sigma only");
    }
  }
  io_detail::CreateFolder((mav0 / "imu0").string());

  {
    io_detail::OutputFile file((mav0 / "imu0" / "data.csv").string());
    auto& out = file.stream();
    out << "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
           "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
    for (const ImuSample& s : dataset.imu) {
      out << fmt::format("{},{},{},{},{},{},{}\n", s.t_ns, Num(s.w_B.x()), Num(s.w_B.y()),
                         Num(s.w_B.z()), Num(s.a_B.x()), Num(s.a_B.y()), Num(s.a_B.z()));
    }
    file.Close();
  }

  const fs::path sensor_yaml = mav0 / "imu0" / "sensor.yaml";
  if (dataset.imu_noise) {
    const ImuNoise& n = *dataset.imu_noise;
    io_detail::OutputFile file(sensor_yaml.string());
    file.stream() << "%YAML:1.0\n"
                  << "sensor_type: imu\n"
                  << "gyroscope_noise_density: " << Num(n.gyro_noise_density)
                  << "  # [ rad / s / sqrt(Hz) ]\n"
                  << "gyroscope_random_walk: " << Num(n.gyro_random_walk)
                  << "  # [ rad / s^2 / sqrt(Hz) ]\n"
                  << "accelerometer_noise_density: " << Num(n.accel_noise_density)
                  << "  # [ m / s^2 / sqrt(Hz) ]\n"
                  << "accelerometer_random_walk: " << Num(n.accel_random_walk)
                  << "  # [ m / s^3 / sqrt(Hz) ]\n";
    file.Close();
  } else {
    RemoveIfPresent(sensor_yaml);
  }

  const fs::path gps_csv = mav0 / "gps0" / "data.csv";
  if (!dataset.gps.empty() && dataset.geo_origin) {
    // N is a NED tangent frame with a geodetic origin: the fixes as a receiver gives them.
    const LocalFrame frame(*dataset.geo_origin);
    std::vector<GeodeticFix> fixes;
    fixes.reserve(dataset.gps.size());
    for (const GpsFix& f : dataset.gps) fixes.push_back(frame.ToGeodetic(f));
    io_detail::CreateFolder((mav0 / "gps0").string());
    WriteGeodeticGpsCsv(gps_csv.string(), fixes, dataset.gps_attacked);
  } else if (!dataset.gps.empty()) {
    bool any_velocity = false;
    for (const GpsFix& f : dataset.gps) any_velocity = any_velocity || f.v_N.has_value();
    io_detail::CreateFolder((mav0 / "gps0").string());
    io_detail::OutputFile file(gps_csv.string());
    auto& out = file.stream();
    out << "#timestamp [ns],p_N_x [m],p_N_y [m],p_N_z [m],sigma_x [m],sigma_y [m],sigma_z [m]";
    if (any_velocity) {
      out << ",v_N_x [m s^-1],v_N_y [m s^-1],v_N_z [m s^-1],sigma_vx [m s^-1],"
             "sigma_vy [m s^-1],sigma_vz [m s^-1]";
    }
    out << "\n";
    for (const GpsFix& f : dataset.gps) {
      const Eigen::Vector3d sigma_p = f.R_p.diagonal().cwiseSqrt();
      out << fmt::format("{},{},{},{},{},{},{}", f.t_ns, Num(f.p_N.x()), Num(f.p_N.y()),
                         Num(f.p_N.z()), Num(sigma_p.x()), Num(sigma_p.y()), Num(sigma_p.z()));
      if (any_velocity && f.v_N) {
        const Eigen::Vector3d sigma_v = f.R_v.diagonal().cwiseSqrt();
        out << fmt::format(",{},{},{},{},{},{}", Num(f.v_N->x()), Num(f.v_N->y()), Num(f.v_N->z()),
                           Num(sigma_v.x()), Num(sigma_v.y()), Num(sigma_v.z()));
      } else if (any_velocity) {
        out << ",,,,,,";
      }
      out << "\n";
    }
    file.Close();
  } else {
    RemoveIfPresent(gps_csv);
  }

  // Air data and magnetometer, in the columns ReadAslDataset reads (the baro's static pressure is
  // the one of its pressure altitude, so that the altitude read back is the one written).
  auto write_sensor = [&](const char* folder, const char* header, std::size_t n, auto&& row) {
    const fs::path csv = mav0 / folder / "data.csv";
    if (n == 0) {
      RemoveIfPresent(csv);
      return;
    }
    io_detail::CreateFolder((mav0 / folder).string());
    io_detail::OutputFile file(csv.string());
    file.stream() << header << "\n";
    for (std::size_t i = 0; i < n; ++i) file.stream() << row(i) << "\n";
    file.Close();
  };
  write_sensor("baro0", "#timestamp [ns],static pressure [kPa],pressure altitude [m]",
               dataset.baro.size(), [&](std::size_t i) {
                 const BaroSample& b = dataset.baro[i];
                 return fmt::format("{},{},{}", b.t_ns,
                                    Num(StaticPressureKpa(b.pressure_altitude_m)),
                                    Num(b.pressure_altitude_m));
               });
  write_sensor("airspeed0", "#timestamp [ns],indicated airspeed [m s^-1],dynamic pressure [kPa]",
               dataset.airspeed.size(), [&](std::size_t i) {
                 const AirspeedSample& a = dataset.airspeed[i];
                 // q = ½ ρ₀ IAS² (the definition of the indicated airspeed), in kPa.
                 const double q_kpa = 0.5 * 1.225 * a.indicated_mps * a.indicated_mps * 1e-3;
                 return fmt::format("{},{},{}", a.t_ns, Num(a.indicated_mps), Num(q_kpa));
               });
  write_sensor("mag0", "#timestamp [ns],h_x,h_y,h_z", dataset.mag.size(), [&](std::size_t i) {
    const MagSample& m = dataset.mag[i];
    return fmt::format("{},{},{},{}", m.t_ns, Num(m.m_B.x()), Num(m.m_B.y()), Num(m.m_B.z()));
  });
  // What the dataset states of a sensor, as the reader's vigil-specific sensor.yaml keys; the
  // file is removed when there is nothing to state.
  struct Stated {
    const char* key;
    const std::optional<double>& value;
    const char* comment;
  };
  const auto write_stated = [&](const char* folder, const char* type, bool has_samples,
                                std::initializer_list<Stated> keys,
                                const std::optional<bool>& zero_sideslip = std::nullopt) {
    const fs::path yaml = mav0 / folder / "sensor.yaml";
    const bool any =
        std::any_of(keys.begin(), keys.end(), [](const Stated& k) { return k.value.has_value(); });
    if (!has_samples || (!any && !zero_sideslip)) {
      RemoveIfPresent(yaml);
      return;
    }
    io_detail::OutputFile file(yaml.string());
    file.stream() << "sensor_type: " << type << "\n";
    for (const Stated& k : keys) {
      if (k.value) file.stream() << k.key << ": " << Num(*k.value) << "  # " << k.comment << "\n";
    }
    if (zero_sideslip) {
      file.stream() << "zero_sideslip: " << (*zero_sideslip ? "true" : "false")
                    << "  # the vehicle flies with no sideslip against the air\n";
    }
    file.Close();
  };
  write_stated(
      "mag0", "magnetometer", !dataset.mag.empty(),
      {{"declination_deg", dataset.mag_declination_deg, "east of north, at the flight"},
       {"sigma_relative", dataset.mag_sigma_relative, "error per axis, fraction of the field"}});
  write_stated("baro0", "barometer", !dataset.baro.empty(),
               {{"sigma_m", dataset.baro_sigma_m, "white noise, m"}});
  write_stated(
      "airspeed0", "airspeed", !dataset.airspeed.empty(),
      {{"sigma_mps", dataset.airspeed_sigma_mps, "white noise of the indicated airspeed, m/s"}},
      dataset.zero_sideslip);

  const fs::path truth_csv = mav0 / "state_groundtruth_estimate0" / "data.csv";
  if (!dataset.truth.empty()) {
    io_detail::CreateFolder((mav0 / "state_groundtruth_estimate0").string());
    WriteEurocGroundTruth(truth_csv.string(), dataset.truth);
  } else {
    RemoveIfPresent(truth_csv);
  }

  const fs::path cam_yaml = mav0 / "cam0" / "sensor.yaml";
  const fs::path features_csv = mav0 / "cam0" / "features.csv";
  if (dataset.camera) {
    io_detail::CreateFolder((mav0 / "cam0").string());
    // The nominal rate from the frame span (the reader does not use it).
    double rate_hz = 20.0;
    if (dataset.frames.size() > 1) {
      rate_hz = static_cast<double>(dataset.frames.size() - 1) /
                ToSeconds(dataset.frames.back().t_ns - dataset.frames.front().t_ns);
    }
    WriteEurocCameraYaml(cam_yaml.string(), *dataset.camera, rate_hz);
  } else {
    RemoveIfPresent(cam_yaml);
  }
  if (!dataset.frames.empty()) {
    if (!dataset.camera) {
      throw InputError(dir + ": camera frames without a calibration cannot be written");
    }
    io_detail::OutputFile file(features_csv.string());
    auto& out = file.stream();
    out << "#timestamp [ns],id,u [px],v [px],x_n,y_n\n";
    for (const CameraFrame& frame : dataset.frames) {
      if (frame.features.empty()) out << frame.t_ns << ",,,,,\n";
      for (const FeatureObservation& o : frame.features) {
        out << fmt::format("{},{},{},{},{},{}\n", frame.t_ns, o.id, Num(o.uv.x()), Num(o.uv.y()),
                           Num(o.xn.x()), Num(o.xn.y()));
      }
    }
    file.Close();
  } else {
    RemoveIfPresent(features_csv);
  }

  io_detail::OutputFile file((mav0 / "vigil.yaml").string());
  YAML::Emitter name;
  name << YAML::DoubleQuoted << dataset.name;
  file.stream() << "# vigil dataset facts not in the EuRoC layout\n"
                << "name: " << name.c_str() << "\n"
                << "g_N: [" << Num(dataset.g_N.x()) << ", " << Num(dataset.g_N.y()) << ", "
                << Num(dataset.g_N.z()) << "]  # gravity in the world frame N, m/s²\n"
                << "pixel_sigma_px: " << Num(dataset.pixel_sigma_px)
                << "  # pixel noise of cam0/features.csv per axis, px\n";
  if (dataset.geo_origin) {
    const GeodeticPoint& o = *dataset.geo_origin;
    file.stream() << "origin: [" << Num(o.lat_deg) << ", " << Num(o.lon_deg) << ", " << Num(o.h_m)
                  << "]  # geodetic origin of N (NED): lat deg, lon deg, "
                  << "WGS-84 height m\n";
  }
  file.Close();
}

}  // namespace vigil
