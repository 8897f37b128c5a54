#include "vigil/io/geodetic_gps_csv.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <fstream>

#include "vigil/core/error.h"
#include "vigil/io/csv.h"
#include "vigil/io/io_util.h"

namespace vigil {
namespace {

using io_detail::Num;

enum Column {
  kTime,
  kLat,
  kLon,
  kAlt,
  kVn,
  kVe,
  kVd,
  kSigmaH,
  kSigmaV,
  kSigmaVel,
  kAttacked,
  kCount
};

constexpr std::array<const char*, kCount> kNames = {
    "timestamp [ns]", "latitude [deg]",     "longitude [deg]", "altitude [m]",
    "v_N [m s^-1]",   "v_E [m s^-1]",       "v_D [m s^-1]",    "sigma_h [m]",
    "sigma_v [m]",    "sigma_vel [m s^-1]", "attacked"};

std::string KnownNames() {
  std::string s;
  for (const char* n : kNames) s += (s.empty() ? "'" : ", '") + std::string(n) + "'";
  return s;
}

/// Index of each known column in the file, -1 when absent.
std::array<int, kCount> MapColumns(const Table& table) {
  std::array<int, kCount> at{};
  at.fill(-1);
  const std::vector<std::string>& header = table.header();
  if (header.empty()) {
    throw InputError(table.path() + ": missing header line (expected '#" + kNames[kTime] + "," +
                     kNames[kLat] + "," + kNames[kLon] + "," + kNames[kAlt] + ",...')");
  }
  if (static_cast<int>(header.size()) != table.columns()) {
    throw InputError(table.path() + ": the header names " + std::to_string(header.size()) +
                     " columns, the rows have " + std::to_string(table.columns()));
  }
  for (int c = 0; c < static_cast<int>(header.size()); ++c) {
    const auto it = std::find(kNames.begin(), kNames.end(), header[static_cast<std::size_t>(c)]);
    if (it == kNames.end()) {
      throw InputError(table.path() + ": header column " + std::to_string(c + 1) + " '" +
                       header[static_cast<std::size_t>(c)] + "' is not a geodetic GPS column (" +
                       KnownNames() + ")");
    }
    const auto k = static_cast<std::size_t>(it - kNames.begin());
    if (at[k] >= 0) {
      throw InputError(table.path() + ": header column '" + std::string(*it) + "' appears twice");
    }
    at[k] = c;
  }
  for (int k = kTime; k <= kAlt; ++k) {
    if (at[static_cast<std::size_t>(k)] != k) {
      throw InputError(table.path() + ": columns 1-4 must be '" + kNames[kTime] + "', '" +
                       kNames[kLat] + "', '" + kNames[kLon] + "', '" + kNames[kAlt] + "'");
    }
  }
  const int velocity = (at[kVn] >= 0) + (at[kVe] >= 0) + (at[kVd] >= 0);
  if (velocity != 0 && velocity != 3) {
    throw InputError(table.path() + ": velocity needs all three columns v_N, v_E, v_D");
  }
  if ((at[kSigmaH] >= 0) != (at[kSigmaV] >= 0)) {
    throw InputError(table.path() + ": accuracy needs both columns sigma_h and sigma_v");
  }
  if (at[kSigmaVel] >= 0 && velocity == 0) {
    throw InputError(table.path() + ": a sigma_vel column without velocity columns");
  }
  return at;
}

double Field(const Table& table, std::size_t r, int c, const char* name) {
  const std::string& text = table.Text(r, c);
  if (text.empty()) {
    throw InputError(table.Where(r) + ": " + name + " (column " + std::to_string(c + 1) +
                     ") is empty");
  }
  return table.Double(r, c);
}

/// True when |a - b| <= 1 % of the larger.
bool Close(double a, double b) {
  return std::abs(a - b) <= 0.01 * std::max(std::abs(a), std::abs(b));
}

bool OffDiagonalSmall(const Eigen::Matrix3d& R) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (i != j && std::abs(R(i, j)) > 0.01 * std::sqrt(std::abs(R(i, i) * R(j, j)))) return false;
    }
  }
  return true;
}

}  // namespace

bool IsGeodeticGpsCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::string line, last_comment;
  while (std::getline(in, line)) {
    const auto b = line.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) continue;
    if (line[b] != '#') break;
    last_comment = line;
  }
  return last_comment.find("latitude") != std::string::npos;
}

GeodeticGpsLog ReadGeodeticGpsCsv(const std::string& path, const GpsAccuracyDefaults& defaults) {
  defaults.Validate("dataset.gps");
  const Table table = Table::Read(path, {Separator::kComma, -1});
  const std::array<int, kCount> at = MapColumns(table);
  GeodeticGpsLog log;
  log.has_accuracy = at[kSigmaH] >= 0;
  log.fixes.reserve(table.rows());
  std::vector<TimeNs> t_ns(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    t_ns[r] = table.Int64(r, kTime);
    const GeodeticPoint p{Field(table, r, kLat, "latitude"), Field(table, r, kLon, "longitude"),
                          Field(table, r, kAlt, "altitude")};
    std::optional<Eigen::Vector3d> v;
    if (at[kVn] >= 0) {
      const int empty = table.Text(r, at[kVn]).empty() + table.Text(r, at[kVe]).empty() +
                        table.Text(r, at[kVd]).empty();
      if (empty != 0 && empty != 3) {
        throw InputError(table.Where(r) + ": v_N, v_E, v_D must be all present or all empty");
      }
      if (empty == 0) {
        v = Eigen::Vector3d(table.Double(r, at[kVn]), table.Double(r, at[kVe]),
                            table.Double(r, at[kVd]));
      }
    }
    const double sigma_h =
        log.has_accuracy ? Field(table, r, at[kSigmaH], "sigma_h") : defaults.sigma_h_m;
    const double sigma_v =
        log.has_accuracy ? Field(table, r, at[kSigmaV], "sigma_v") : defaults.sigma_v_m;
    double sigma_vel = defaults.sigma_vel_mps;
    if (at[kSigmaVel] >= 0) {
      if (v) {
        sigma_vel = Field(table, r, at[kSigmaVel], "sigma_vel");
      } else if (!table.Text(r, at[kSigmaVel]).empty()) {
        throw InputError(table.Where(r) + ": sigma_vel given for a fix without velocity");
      }
    }
    GeodeticFix fix = MakeGeodeticFix(t_ns[r], p, sigma_h, sigma_v, v, sigma_vel);
    RequireValidGeodeticFix(fix, table.Where(r));
    log.fixes.push_back(std::move(fix));
    if (at[kAttacked] >= 0) {
      const std::int64_t a = table.Int64(r, at[kAttacked]);
      if (a != 0 && a != 1) {
        throw InputError(table.Where(r) + ": attacked (column " +
                         std::to_string(at[kAttacked] + 1) + ") must be 0 or 1, found " +
                         std::to_string(a));
      }
      log.attacked.push_back(a == 1);
    }
  }
  RequireStrictlyIncreasing(table, t_ns);
  return log;
}

GeodeticGpsLog ReadSimGpsFile(const GpsSimOptions& gps) {
  if (gps.file.empty()) throw InputError("sim.gps.file: no file is set");
  GpsAccuracyDefaults defaults;
  defaults.sigma_h_m = gps.sigma_horizontal_m;
  defaults.sigma_v_m = gps.sigma_vertical_m;
  defaults.sigma_vel_mps = gps.sigma_velocity_mps;
  try {
    gps.Validate("sim.gps");  // names the sim.gps sigmas before the reader sees them
    return ReadGeodeticGpsCsv(gps.file, defaults);
  } catch (const InputError& e) {
    const std::string what = e.what();
    if (what.rfind("sim.gps.", 0) == 0) throw;
    throw InputError("sim.gps.file: " + what);
  }
}

void WriteGeodeticGpsCsv(const std::string& path, const std::vector<GeodeticFix>& fixes,
                         const std::vector<bool>& attacked) {
  if (!attacked.empty() && attacked.size() != fixes.size()) {
    throw InputError(path + ": " + std::to_string(attacked.size()) + " attack labels for " +
                     std::to_string(fixes.size()) + " fixes");
  }
  bool any_velocity = false;
  for (const GeodeticFix& f : fixes) {
    RequireValidGeodeticFix(f, path + ": fix at t_ns " + std::to_string(f.t_ns));
    const Eigen::Matrix3d& R = f.R_p_NED;
    if (!Close(R(0, 0), R(1, 1)) || !OffDiagonalSmall(R)) {
      throw InputError(path + ": fix at t_ns " + std::to_string(f.t_ns) +
                       ": position covariance is not diag(sigma_h², sigma_h², sigma_v²); the "
                       "file stores sigma_h and sigma_v only");
    }
    if (f.v_NED) {
      any_velocity = true;
      const Eigen::Matrix3d& V = f.R_v_NED;
      if (!Close(V(0, 0), V(1, 1)) || !Close(V(0, 0), V(2, 2)) || !OffDiagonalSmall(V)) {
        throw InputError(path + ": fix at t_ns " + std::to_string(f.t_ns) +
                         ": velocity covariance is not sigma_vel² I; the file stores sigma_vel "
                         "only");
      }
    }
  }
  io_detail::OutputFile file(path);
  auto& out = file.stream();
  out << "#" << kNames[kTime] << "," << kNames[kLat] << "," << kNames[kLon] << "," << kNames[kAlt];
  if (any_velocity) out << "," << kNames[kVn] << "," << kNames[kVe] << "," << kNames[kVd];
  out << "," << kNames[kSigmaH] << "," << kNames[kSigmaV];
  if (any_velocity) out << "," << kNames[kSigmaVel];
  if (!attacked.empty()) out << "," << kNames[kAttacked];
  out << "\n";
  for (std::size_t i = 0; i < fixes.size(); ++i) {
    const GeodeticFix& f = fixes[i];
    out << fmt::format("{},{},{},{}", f.t_ns, Num(f.position.lat_deg), Num(f.position.lon_deg),
                       Num(f.position.h_m));
    if (any_velocity) {
      if (f.v_NED) {
        out << fmt::format(",{},{},{}", Num(f.v_NED->x()), Num(f.v_NED->y()), Num(f.v_NED->z()));
      } else {
        out << ",,,";
      }
    }
    out << "," << Num(std::sqrt(0.5 * (f.R_p_NED(0, 0) + f.R_p_NED(1, 1)))) << ","
        << Num(std::sqrt(f.R_p_NED(2, 2)));
    if (any_velocity) {
      out << ",";
      if (f.v_NED) out << Num(std::sqrt(f.R_v_NED.trace() / 3.0));
    }
    if (!attacked.empty()) out << "," << (attacked[i] ? 1 : 0);
    out << "\n";
  }
  file.Close();
}

void WriteGeodeticEstimateCsv(const std::string& path, const std::vector<EstimateSample>& estimate,
                              const LocalFrame& frame) {
  io_detail::OutputFile file(path);
  auto& out = file.stream();
  out << "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],v_N [m s^-1],v_E [m s^-1],"
         "v_D [m s^-1],sigma_N [m],sigma_E [m],sigma_D [m]\n";
  for (const EstimateSample& e : estimate) {
    const GeodeticEstimate g = frame.ToGeodetic(e);
    const Eigen::Vector3d sigma = g.P_p_NED.diagonal().cwiseMax(0.0).cwiseSqrt();
    out << fmt::format("{},{},{},{},{},{},{},{},{},{}\n", g.t_ns, Num(g.position.lat_deg),
                       Num(g.position.lon_deg), Num(g.position.h_m), Num(g.v_NED.x()),
                       Num(g.v_NED.y()), Num(g.v_NED.z()), Num(sigma.x()), Num(sigma.y()),
                       Num(sigma.z()));
  }
  file.Close();
}

}  // namespace vigil
