#include "vigil/io/run_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>

#include "vigil/core/error.h"
#include "vigil/io/csv.h"
#include "vigil/io/io_util.h"
#include "vigil/io/run_extras_json.h"
#include "vigil/io/trajectory_io.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;
using io_detail::Num;

// ---- column layouts -------------------------------------------------------------------------

void AddVec(std::vector<std::string>& cols, const std::string& stem, const std::string& unit) {
  for (const char* axis : {"x", "y", "z"}) cols.push_back(stem + "_" + axis + unit);
}

/// The six unique entries of a symmetric 3x3 block, row-major upper triangle.
constexpr int kUpper[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
constexpr const char* kUpperNames[6] = {"xx", "xy", "xz", "yy", "yz", "zz"};

void AddSym(std::vector<std::string>& cols, const std::string& stem, const std::string& unit) {
  for (const char* name : kUpperNames) cols.push_back(stem + "_" + name + unit);
}

/// t_ns, p_NB, q_BN (w x y z), v_N, beta_a, beta_w: shared by estimate.csv and truth.csv.
std::vector<std::string> StateColumns() {
  std::vector<std::string> cols = {"t_ns"};
  AddVec(cols, "p_NB", "_m");
  for (const char* c : {"w", "x", "y", "z"}) cols.push_back(std::string("q_BN_") + c);
  AddVec(cols, "v_N", "_mps");
  AddVec(cols, "beta_a", "_mps2");
  AddVec(cols, "beta_w", "_rps");
  return cols;
}
constexpr int kStateColumns = 17;

std::vector<std::string> EstimateColumns() {
  std::vector<std::string> cols = StateColumns();
  AddSym(cols, "P_p", "_m2");
  AddSym(cols, "P_theta", "_rad2");
  AddSym(cols, "P_v", "_m2ps2");
  AddVec(cols, "sigma_beta_a", "_mps2");
  AddVec(cols, "sigma_beta_w", "_rps");
  return cols;
}

std::vector<std::string> UpdateColumns() {
  return {"t_ns",         "kind",         "dof",          "nis",  "gate", "accepted", "reason",
          "innovation_0", "innovation_1", "innovation_2", "S_00", "S_11", "S_22"};
}

std::vector<std::string> ErrorColumns() {
  std::vector<std::string> cols = {"t_ns", "d_m", "e2d_m", "drift_pct"};
  AddVec(cols, "err_p_N", "_m");
  AddVec(cols, "err_v_N", "_mps");
  AddVec(cols, "err_theta_B", "_rad");
  AddVec(cols, "sigma_p_N", "_m");
  AddVec(cols, "sigma_v_N", "_mps");
  AddVec(cols, "sigma_theta_B", "_rad");
  cols.push_back("nees_pos");
  cols.push_back("nees_att");
  return cols;
}

// ---- measurement kinds ----------------------------------------------------------------------

constexpr MeasurementKind kKinds[] = {
    MeasurementKind::kGpsPosition, MeasurementKind::kGpsVelocity,    MeasurementKind::kCamera,
    MeasurementKind::kZupt,        MeasurementKind::kBaro,           MeasurementKind::kAirspeed,
    MeasurementKind::kMag,         MeasurementKind::kMagDeclination, MeasurementKind::kMapPosition,
    MeasurementKind::kSideslip};

// ---- writing helpers ------------------------------------------------------------------------

std::string Vec(const Eigen::Vector3d& v) {
  return Num(v.x()) + "," + Num(v.y()) + "," + Num(v.z());
}

std::string Sym(const Eigen::Matrix3d& M) {
  std::string out;
  for (int k = 0; k < 6; ++k) out += (k ? "," : "") + Num(M(kUpper[k][0], kUpper[k][1]));
  return out;
}

std::string StateRow(TimeNs t_ns, const Eigen::Vector3d& p_NB, const Eigen::Quaterniond& q_BN,
                     const Eigen::Vector3d& v_N, const Eigen::Vector3d& beta_a,
                     const Eigen::Vector3d& beta_w) {
  return fmt::format("{},{},{},{},{},{},{},{},{}", t_ns, Vec(p_NB), Num(q_BN.w()), Num(q_BN.x()),
                     Num(q_BN.y()), Num(q_BN.z()), Vec(v_N), Vec(beta_a), Vec(beta_w));
}

std::string CsvSafe(const std::string& text) {
  std::string out = text;
  for (char& c : out) {
    if (c == ',') c = ';';
    if (c == '\n' || c == '\r') c = ' ';
  }
  return out;
}

void WriteText(const std::string& path, const std::string& text) {
  io_detail::OutputFile file(path);
  file.stream() << text;
  file.Close();
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(path + ": read error");
  return text.str();
}

// ---- reading helpers ------------------------------------------------------------------------

Eigen::Vector3d ReadVec(const Table& t, std::size_t r, int c) {
  return {t.Double(r, c), t.Double(r, c + 1), t.Double(r, c + 2)};
}

Eigen::Vector3d ReadVecOrNonFinite(const Table& t, std::size_t r, int c) {
  return {io_detail::DoubleOrNonFinite(t, r, c), io_detail::DoubleOrNonFinite(t, r, c + 1),
          io_detail::DoubleOrNonFinite(t, r, c + 2)};
}

Eigen::Matrix3d ReadSym(const Table& t, std::size_t r, int c) {
  Eigen::Matrix3d M;
  for (int k = 0; k < 6; ++k) {
    const int i = kUpper[k][0], j = kUpper[k][1];
    M(i, j) = M(j, i) = t.Double(r, c + k);
  }
  return M;
}

/// The state columns of one row of estimate.csv or truth.csv.
TruthSample ReadState(const Table& t, std::size_t r) {
  TruthSample s;
  s.t_ns = t.Int64(r, 0);
  s.p_NB = ReadVec(t, r, 1);
  s.q_BN = io_detail::CheckedUnitQuaternion(t.Double(r, 4), t.Double(r, 5), t.Double(r, 6),
                                            t.Double(r, 7), t.Where(r));
  s.v_N = ReadVec(t, r, 8);
  s.beta_a = ReadVec(t, r, 11);
  s.beta_w = ReadVec(t, r, 14);
  return s;
}

/// A table with our own header, or nullopt for a file that has no data rows (header only).
std::optional<Table> ReadOwnTable(const std::string& path, const std::vector<std::string>& cols) {
  if (io_detail::FirstDataLine(path).empty()) return std::nullopt;
  Table table = Table::Read(path, {Separator::kComma, static_cast<int>(cols.size())});
  io_detail::RequireHeader(table, cols);
  return table;
}

std::vector<TimeNs> Times(const Table& t) {
  std::vector<TimeNs> t_ns(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) t_ns[r] = t.Int64(r, 0);
  return t_ns;
}

std::vector<EstimateSample> ReadEstimateCsv(const std::string& path) {
  const std::optional<Table> table = ReadOwnTable(path, EstimateColumns());
  if (!table) return {};
  const Table& t = *table;
  std::vector<EstimateSample> out(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const TruthSample s = ReadState(t, r);
    EstimateSample& e = out[r];
    e.t_ns = s.t_ns;
    e.p_NB = s.p_NB;
    e.q_BN = s.q_BN;
    e.v_N = s.v_N;
    e.beta_a = s.beta_a;
    e.beta_w = s.beta_w;
    int empty = 0;
    for (int c = kStateColumns; c < t.columns(); ++c) empty += t.Text(r, c).empty();
    if (empty == t.columns() - kStateColumns) {
      e.has_covariance = false;
      continue;
    }
    if (empty != 0) {
      throw InputError(t.Where(r) + ": covariance columns must be all present or all empty");
    }
    e.P_p = ReadSym(t, r, kStateColumns);
    e.P_theta = ReadSym(t, r, kStateColumns + 6);
    e.P_v_N = ReadSym(t, r, kStateColumns + 12);
    e.sigma_beta_a = ReadVec(t, r, kStateColumns + 18);
    e.sigma_beta_w = ReadVec(t, r, kStateColumns + 21);
    e.has_covariance = true;
  }
  RequireStrictlyIncreasing(t, Times(t));
  return out;
}

std::vector<TruthSample> ReadTruthCsv(const Table& t) {
  io_detail::RequireHeader(t, StateColumns());
  if (t.columns() != kStateColumns) {
    throw InputError(t.Where(0) + ": expected " + std::to_string(kStateColumns) +
                     " columns, found " + std::to_string(t.columns()));
  }
  std::vector<TruthSample> out(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) out[r] = ReadState(t, r);
  RequireStrictlyIncreasing(t, Times(t));
  return out;
}

/// Leading present fields among `count` columns from `c`; the rest must be empty.
Eigen::VectorXd ReadPadded(const Table& t, std::size_t r, int c, int count) {
  int n = 0;
  while (n < count && !t.Text(r, c + n).empty()) ++n;
  for (int k = n; k < count; ++k) {
    if (!t.Text(r, c + k).empty()) {
      throw InputError(t.Where(r) + ": column " + std::to_string(c + k + 1) +
                       ": value after an empty field (padding must be at the end)");
    }
  }
  Eigen::VectorXd v(n);
  for (int k = 0; k < n; ++k) v[k] = io_detail::DoubleOrNonFinite(t, r, c + k);
  return v;
}

std::vector<UpdateReport> ReadUpdatesCsv(const std::string& path) {
  const std::optional<Table> table = ReadOwnTable(path, UpdateColumns());
  if (!table) return {};
  const Table& t = *table;
  std::vector<UpdateReport> out(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    UpdateReport& u = out[r];
    u.t_ns = t.Int64(r, 0);
    if (r > 0 && u.t_ns < out[r - 1].t_ns) {
      throw InputError(t.Where(r) + ": timestamp " + std::to_string(u.t_ns) +
                       " goes back from the previous row's (line " + std::to_string(t.line(r - 1)) +
                       ")");
    }
    const std::string& kind = t.Text(r, 1);
    bool known = false;
    for (const MeasurementKind k : kKinds) {
      if (kind == ToString(k)) {
        u.kind = k;
        known = true;
      }
    }
    if (!known) {
      throw InputError(t.Where(r) + ": column 2: unknown measurement kind '" + kind + "'");
    }
    const std::int64_t dof = t.Int64(r, 2);
    if (dof < 0 || dof > 100000) {
      throw InputError(t.Where(r) + ": column 3: dof " + std::to_string(dof) + " out of range");
    }
    u.dof = static_cast<int>(dof);
    u.nis = io_detail::DoubleOrNonFinite(t, r, 3);
    u.gate = io_detail::DoubleOrNonFinite(t, r, 4);
    const std::string& accepted = t.Text(r, 5);
    if (accepted != "0" && accepted != "1") {
      throw InputError(t.Where(r) + ": column 6: accepted must be 0 or 1, got '" + accepted + "'");
    }
    u.accepted = accepted == "1";
    u.reason = t.Text(r, 6);
    u.innovation = ReadPadded(t, r, 7, 3);
    const Eigen::VectorXd S_diag = ReadPadded(t, r, 10, 3);
    u.S = S_diag.asDiagonal();
  }
  return out;
}

std::vector<ErrorSample> ReadErrorsCsv(const std::string& path) {
  const std::optional<Table> table = ReadOwnTable(path, ErrorColumns());
  if (!table) return {};
  const Table& t = *table;
  std::vector<ErrorSample> out(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    ErrorSample& e = out[r];
    e.t_ns = t.Int64(r, 0);
    // Errors may legitimately be NaN (drift_pct while d = 0, NEES without covariance).
    e.d_m = io_detail::DoubleOrNonFinite(t, r, 1);
    e.e2d_m = io_detail::DoubleOrNonFinite(t, r, 2);
    e.drift_pct = io_detail::DoubleOrNonFinite(t, r, 3);
    e.err_p_N = ReadVecOrNonFinite(t, r, 4);
    e.err_v_N = ReadVecOrNonFinite(t, r, 7);
    e.err_theta_B = ReadVecOrNonFinite(t, r, 10);
    e.sigma_p_N = ReadVecOrNonFinite(t, r, 13);
    e.sigma_v_N = ReadVecOrNonFinite(t, r, 16);
    e.sigma_theta_B = ReadVecOrNonFinite(t, r, 19);
    e.nees_pos = io_detail::DoubleOrNonFinite(t, r, 22);
    e.nees_att = io_detail::DoubleOrNonFinite(t, r, 23);
  }
  RequireStrictlyIncreasing(t, Times(t));
  return out;
}

std::vector<IntegrityRecord> ReadIntegrityCsv(const std::string& path) {
  const std::optional<Table> table = ReadOwnTable(path, IntegrityRecord::ColumnNames());
  if (!table) return {};
  const Table& t = *table;
  std::vector<IntegrityRecord> out(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    IntegrityRecord& x = out[r];
    x.t_ns = t.Int64(r, 0);
    x.t1 = io_detail::DoubleOrNonFinite(t, r, 1);
    x.t1_gate = io_detail::DoubleOrNonFinite(t, r, 2);
    x.t1_threshold = io_detail::DoubleOrNonFinite(t, r, 3);
    x.t2 = io_detail::DoubleOrNonFinite(t, r, 4);
    x.t2_threshold = io_detail::DoubleOrNonFinite(t, r, 5);
    x.t3 = io_detail::DoubleOrNonFinite(t, r, 6);
    x.t3_threshold = io_detail::DoubleOrNonFinite(t, r, 7);
    const std::string& state = t.Text(r, 8);
    bool known = false;
    for (const IntegrityState s :
         {IntegrityState::kTrusted, IntegrityState::kSuspect, IntegrityState::kRejected}) {
      if (state == ToString(s)) {
        x.state = s;
        known = true;
      }
    }
    if (!known) throw InputError(t.Where(r) + ": column 9: unknown state '" + state + "'");
    const auto flag = [&](int column) {
      const std::string& v = t.Text(r, column);
      if (v != "0" && v != "1") {
        throw InputError(t.Where(r) + ": column " + std::to_string(column + 1) +
                         ": expected 0 or 1, got '" + v + "'");
      }
      return v == "1";
    };
    x.fuse = flag(9);
    x.reset_to_gps = flag(10);
    x.reason = t.Text(r, 11);
    const std::optional<IntegrityEvent> event = ParseIntegrityEvent(t.Text(r, 12));
    if (!event) throw InputError(t.Where(r) + ": column 13: unknown event '" + t.Text(r, 12) + "'");
    x.event = *event;
    x.jamming = flag(13);
  }
  return out;
}

/// Calls f(name, field) for every Metrics field, in declaration order.
template <class M, class F>
void ForEachMetric(M& m, F&& f) {
  f("flight_s", m.flight_s);
  f("distance_m", m.distance_m);
  f("gps_loss_t_s", m.gps_loss_t_s);
  f("drift_pct_final", m.drift_pct_final);
  f("drift_pct_from_gps_loss", m.drift_pct_from_gps_loss);
  f("e2d_final_m", m.e2d_final_m);
  f("e2d_max_m", m.e2d_max_m);
  f("e3d_final_m", m.e3d_final_m);
  f("ate_m", m.ate_m);
  f("rpe_100m_m", m.rpe_100m_m);
  f("nees_pos_mean", m.nees_pos_mean);
  f("nees_att_mean", m.nees_att_mean);
  f("nis_gps_mean", m.nis_gps_mean);
  f("gps_fixes_accepted", m.gps_fixes_accepted);
  f("gps_fixes_rejected", m.gps_fixes_rejected);
  f("wall_s", m.wall_s);
  f("realtime_factor", m.realtime_factor);
  f("nees_pos_mean_after_gps_loss", m.nees_pos_mean_after_gps_loss);
  f("nees_att_mean_after_gps_loss", m.nees_att_mean_after_gps_loss);
  f("e2d_rms_after_gps_loss_m", m.e2d_rms_after_gps_loss_m);
  f("camera_frames", m.camera_frames);
  f("frame_ms_mean", m.frame_ms_mean);
  f("frame_ms_p99", m.frame_ms_p99);
  f("triangulation_ms_per_frame", m.triangulation_ms_per_frame);
  f("update_ms_per_frame", m.update_ms_per_frame);
  f("visual_features_used", m.visual_features_used);
  f("visual_features_rejected_triangulation", m.visual_features_rejected_triangulation);
  f("visual_features_rejected_gate", m.visual_features_rejected_gate);
  f("visual_slam_initialized", m.visual_slam_initialized);
  f("visual_slam_updates", m.visual_slam_updates);
  f("visual_slam_rejected_gate", m.visual_slam_rejected_gate);
  f("visual_slam_rejected_init", m.visual_slam_rejected_init);
  f("visual_ground_rows", m.visual_ground_rows);
  f("visual_ground_rows_rejected", m.visual_ground_rows_rejected);
  f("visual_ground_rows_rough", m.visual_ground_rows_rough);
  f("gps_attack_detected", m.gps_attack_detected);
  f("gps_detect_delay_s", m.gps_detect_delay_s);
  f("e2d_max_during_attack_m", m.e2d_max_during_attack_m);
  f("gps_false_alarms", m.gps_false_alarms);
  f("monitor_degraded_s", m.monitor_degraded_s);
  f("gps_refused_s", m.gps_refused_s);
  f("integrity_restores", m.integrity_restores);
  f("gps_readmissions", m.gps_readmissions);
  f("init_source", m.init_source);
  f("eval_alignment", m.eval_alignment);
  f("status_final", m.status_final);
  f("diverged_at_s", m.diverged_at_s);
  f("diverged_cause", m.diverged_cause);
  f("nav_reinits", m.nav_reinits);
  f("gps_fixes_late", m.gps_fixes_late);
  f("imu_refused", m.imu_refused);
  f("zupt_updates", m.zupt_updates);
  f("baro_updates_accepted", m.baro_updates_accepted);
  f("baro_updates_rejected", m.baro_updates_rejected);
  f("airspeed_updates_accepted", m.airspeed_updates_accepted);
  f("airspeed_updates_rejected", m.airspeed_updates_rejected);
  f("mag_updates_accepted", m.mag_updates_accepted);
  f("mag_updates_rejected", m.mag_updates_rejected);
  f("sideslip_updates_accepted", m.sideslip_updates_accepted);
  f("sideslip_updates_rejected", m.sideslip_updates_rejected);
  f("map_fixes_accepted", m.map_fixes_accepted);
  f("map_fixes_rejected", m.map_fixes_rejected);
  f("map_nis_mean", m.map_nis_mean);
  f("backend", m.backend);
  f("backend_ate_m", m.backend_ate_m);
  f("filter_ate_m", m.filter_ate_m);
  f("backend_ate_outage_m", m.backend_ate_outage_m);
  f("filter_ate_outage_m", m.filter_ate_outage_m);
  f("live_step_max_m", m.live_step_max_m);
  f("filter_step_max_m", m.filter_step_max_m);
  f("backend_resets", m.backend_resets);
  f("backend_keyframes", m.backend_keyframes);
  f("backend_fixes", m.backend_fixes);
  f("backend_window_max", m.backend_window_max);
  f("backend_imu_links_missing", m.backend_imu_links_missing);
  f("backend_solve_ms_mean", m.backend_solve_ms_mean);
  f("backend_solve_ms_p99", m.backend_solve_ms_p99);
  f("backend_ms_per_keyframe", m.backend_ms_per_keyframe);
}

/// Keys of RunFolderSummary::run_info that metrics.json may carry besides the metrics.
constexpr const char* kRunInfoKeys[] = {"images_source", "map"};

const nlohmann::json& Member(const nlohmann::json& j, const char* key, const std::string& where) {
  const auto it = j.find(key);
  if (it == j.end()) throw InputError(where + ": missing key '" + key + "'");
  return *it;
}

}  // namespace

// ---- metrics --------------------------------------------------------------------------------

nlohmann::json MetricsToJson(const Metrics& metrics) {
  nlohmann::json j = nlohmann::json::object();
  ForEachMetric(metrics, [&](const char* name, const auto& value) {
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, double>) {
      j[name] = std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
    } else {
      j[name] = value;
    }
  });
  return j;
}

Metrics MetricsFromJson(const nlohmann::json& json, const std::string& where) {
  if (!json.is_object()) throw InputError(where + ": expected a JSON object");
  Metrics m;
  std::vector<std::string> known = {"label", "scenario", "seed", "g_N"};
  for (const std::string& key : RunExtrasJsonKeys()) known.push_back(key);  // read by the caller
  for (const char* key : kRunInfoKeys) known.emplace_back(key);
  ForEachMetric(m, [&](const char* name, auto& field) {
    known.emplace_back(name);
    using T = std::decay_t<decltype(field)>;
    if constexpr (std::is_same_v<T, std::string>) {
      // Added with the Navigator: older run folders do not have them.
      const auto it = json.find(name);
      if (it == json.end()) return;
      if (!it->is_string()) throw InputError(where + ": " + name + ": expected a string");
      field = it->get<std::string>();
      return;
    }
    const std::string key = name;
    if ((key == "diverged_at_s" || key == "gps_fixes_late" || key == "imu_refused" ||
         key == "zupt_updates" || key.rfind("visual_ground_rows", 0) == 0 ||
         key.find("_updates_accepted") != std::string::npos ||
         key.find("_updates_rejected") != std::string::npos) &&
        json.find(name) == json.end()) {
      return;  // added with the Navigator
    }
    const nlohmann::json& v = Member(json, name, where);
    if constexpr (std::is_same_v<T, double>) {
      if (v.is_null()) {
        field = std::numeric_limits<double>::quiet_NaN();
      } else if (v.is_number()) {
        field = v.get<double>();
      } else {
        throw InputError(where + ": " + name + ": expected a number or null, got " + v.dump());
      }
    } else {
      if (!v.is_number_integer() || v.get<std::int64_t>() < std::numeric_limits<int>::min() ||
          v.get<std::int64_t>() > std::numeric_limits<int>::max()) {
        throw InputError(where + ": " + name + ": expected an integer, got " + v.dump());
      }
      field = v.get<int>();
    }
  });
  for (const auto& [key, value] : json.items()) {
    if (std::find(known.begin(), known.end(), key) == known.end()) {
      throw InputError(where + ": unknown key '" + key + "'");
    }
  }
  return m;
}

// ---- run folder -----------------------------------------------------------------------------

// ---- streaming writer -----------------------------------------------------------------------

namespace {

std::string EstimateLine(const EstimateSample& e) {
  std::string line = StateRow(e.t_ns, e.p_NB, e.q_BN, e.v_N, e.beta_a, e.beta_w);
  if (e.has_covariance) {
    line += "," + Sym(e.P_p) + "," + Sym(e.P_theta) + "," + Sym(e.P_v_N) + "," +
            Vec(e.sigma_beta_a) + "," + Vec(e.sigma_beta_w) + "\n";
  } else {
    line += std::string(EstimateColumns().size() - kStateColumns, ',') + "\n";
  }
  return line;
}

std::string UpdateLine(const UpdateReport& u) {
  std::string line = fmt::format("{},{},{},{},{},{},{}", u.t_ns, ToString(u.kind), u.dof,
                                 Num(u.nis), Num(u.gate), u.accepted ? 1 : 0, CsvSafe(u.reason));
  for (int i = 0; i < 3; ++i) line += "," + (i < u.innovation.size() ? Num(u.innovation[i]) : "");
  for (int i = 0; i < 3; ++i) {
    line += "," + (i < u.S.rows() && i < u.S.cols() ? Num(u.S(i, i)) : std::string());
  }
  return line + "\n";
}

}  // namespace

struct RunFolderWriter::Files {
  explicit Files(const fs::path& root)
      : tum((root / "trajectory.tum").string()),
        tum_live((root / "trajectory_live.tum").string()),
        estimate((root / "estimate.csv").string()),
        truth((root / "truth.csv").string()),
        updates((root / "updates.csv").string()),
        errors((root / "errors.csv").string()) {}
  io_detail::OutputFile tum, tum_live, estimate, truth, updates, errors;
};

RunFolderWriter::RunFolderWriter(const std::string& dir) : dir_(dir) {
  io_detail::CreateFolder(dir);
  files_ = std::make_unique<Files>(fs::path(dir));
  files_->tum.stream() << TumHeaderLine();
  files_->tum_live.stream() << TumHeaderLine();
  files_->estimate.stream() << io_detail::HeaderLine(EstimateColumns()) << "\n";
  files_->truth.stream() << io_detail::HeaderLine(StateColumns()) << "\n";
  files_->updates.stream() << io_detail::HeaderLine(UpdateColumns()) << "\n";
  files_->errors.stream() << io_detail::HeaderLine(ErrorColumns()) << "\n";
}

RunFolderWriter::~RunFolderWriter() = default;

void RunFolderWriter::OnEstimate(const EstimateSample& e) {
  files_->tum_live.stream() << TumLine({e.t_ns, e.p_NB, e.q_BN});
  files_->estimate.stream() << EstimateLine(e);
}

void RunFolderWriter::OnWritten(const PoseSample& p) {
  files_->tum.stream() << TumLine({p.t_ns, p.p_NB, p.q_BN});
}

void RunFolderWriter::OnUpdate(const UpdateReport& u) {
  files_->updates.stream() << UpdateLine(u);
  if (u.t_ns < last_update_ns_) updates_sorted_ = false;
  last_update_ns_ = std::max(last_update_ns_, u.t_ns);
}

void RunFolderWriter::OnError(const TruthSample& truth, const ErrorSample& error) {
  WriteTruth(truth);
  WriteError(error);
}

void RunFolderWriter::WriteTruth(const TruthSample& s) {
  files_->truth.stream() << StateRow(s.t_ns, s.p_NB, s.q_BN, s.v_N, s.beta_a, s.beta_w) << "\n";
}

void RunFolderWriter::WriteError(const ErrorSample& e) {
  files_->errors.stream() << fmt::format(
      "{},{},{},{},{},{},{},{},{},{},{},{}\n", e.t_ns, Num(e.d_m), Num(e.e2d_m), Num(e.drift_pct),
      Vec(e.err_p_N), Vec(e.err_v_N), Vec(e.err_theta_B), Vec(e.sigma_p_N), Vec(e.sigma_v_N),
      Vec(e.sigma_theta_B), Num(e.nees_pos), Num(e.nees_att));
}

void RunFolderWriter::Finish(const RunFolderSummary& summary) {
  files_->tum.Close();
  files_->tum_live.Close();
  files_->estimate.Close();
  files_->truth.Close();
  files_->updates.Close();
  files_->errors.Close();
  files_.reset();
  const fs::path root(dir_);
  if (!summary.extra_updates.empty() || !updates_sorted_) {
    // Merge the late reports (the integrity gate's) into updates.csv by time, the streamed ones
    // first at equal times, reading the file line by line.
    std::vector<UpdateReport> extra = summary.extra_updates;
    std::stable_sort(extra.begin(), extra.end(),
                     [](const UpdateReport& a, const UpdateReport& b) { return a.t_ns < b.t_ns; });
    const std::string path = (root / "updates.csv").string();
    const std::string merged = path + ".merge";
    {
      std::ifstream in(path);
      if (!in) throw InputError(path + ": cannot open file");
      io_detail::OutputFile file(merged);
      auto& out = file.stream();
      std::string line;
      std::size_t k = 0;
      while (std::getline(in, line)) {
        if (!line.empty() && line[0] != '#') {
          const TimeNs t = std::stoll(line.substr(0, line.find(',')));
          while (k < extra.size() && extra[k].t_ns < t) out << UpdateLine(extra[k++]);
        }
        out << line << "\n";
      }
      while (k < extra.size()) out << UpdateLine(extra[k++]);
      file.Close();
    }
    fs::rename(merged, path);
  }
  if (!summary.warnings.empty()) {
    io_detail::OutputFile file((root / "warnings.txt").string());
    for (const std::string& w : summary.warnings) file.stream() << w << "\n";
    file.Close();
  }
  {
    io_detail::OutputFile file((root / "integrity.csv").string());
    auto& out = file.stream();
    out << io_detail::HeaderLine(IntegrityRecord::ColumnNames()) << "\n";
    for (const IntegrityRecord& r : summary.integrity) {
      out << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", r.t_ns, Num(r.t1),
                         Num(r.t1_gate), Num(r.t1_threshold), Num(r.t2), Num(r.t2_threshold),
                         Num(r.t3), Num(r.t3_threshold), ToString(r.state), r.fuse ? 1 : 0,
                         r.reset_to_gps ? 1 : 0, CsvSafe(r.reason), ToString(r.event),
                         r.jamming ? 1 : 0);
    }
    file.Close();
  }
  nlohmann::json metrics = MetricsToJson(summary.metrics);
  metrics["label"] = summary.label;
  metrics["scenario"] = summary.scenario;
  metrics["seed"] = summary.seed;
  metrics["g_N"] = {summary.g_N.x(), summary.g_N.y(), summary.g_N.z()};
  for (const auto& [key, value] : summary.run_info.items()) metrics[key] = value;
  WriteText((root / "metrics.json").string(), metrics.dump(2) + "\n");
  WriteText((root / "resolved_config.yaml").string(), summary.resolved_config_yaml);
}

void WriteRunFolder(const RunRecord& record, const std::string& dir,
                    const nlohmann::json& run_info) {
  RunFolderWriter writer(dir);
  for (const EstimateSample& e : record.estimate) {
    writer.OnEstimate(e);
    if (record.written.empty()) writer.OnWritten({e.t_ns, e.p_NB, e.q_BN});
  }
  for (const PoseSample& p : record.written) writer.OnWritten(p);
  for (const TruthSample& s : record.truth) writer.WriteTruth(s);
  for (const UpdateReport& u : record.updates) writer.OnUpdate(u);
  for (const ErrorSample& e : record.errors) writer.WriteError(e);
  RunFolderSummary summary;
  summary.label = record.label;
  summary.scenario = record.scenario;
  summary.seed = record.seed;
  summary.g_N = record.g_N;
  summary.metrics = record.metrics;
  summary.integrity = record.integrity;
  summary.run_info = run_info;
  // What the record knows itself (outage figures, onboard comparison, geodetic origin, how it was
  // initialised) takes precedence over the caller's run_info.
  nlohmann::json extras = nlohmann::json::object();
  AddRunExtrasToJson(record, extras);
  for (const auto& [key, value] : extras.items()) summary.run_info[key] = value;
  summary.warnings = record.warnings;
  summary.resolved_config_yaml = record.resolved_config_yaml;
  writer.Finish(summary);
}

RunRecord ReadRunFolder(const std::string& dir) {
  const fs::path root(dir);
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw InputError(dir + ": no such run folder");
  RunRecord record;

  const std::string metrics_path = (root / "metrics.json").string();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadText(metrics_path));
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(metrics_path + ": invalid JSON: " + e.what());
  }
  record.metrics = MetricsFromJson(j, metrics_path);
  ReadRunExtrasFromJson(j, metrics_path, record);
  const nlohmann::json& label = Member(j, "label", metrics_path);
  const nlohmann::json& scenario = Member(j, "scenario", metrics_path);
  const nlohmann::json& seed = Member(j, "seed", metrics_path);
  if (!label.is_string()) throw InputError(metrics_path + ": label: expected a string");
  if (!scenario.is_string()) throw InputError(metrics_path + ": scenario: expected a string");
  if (!seed.is_number_unsigned()) {
    throw InputError(metrics_path + ": seed: expected a non-negative integer, got " + seed.dump());
  }
  record.label = label.get<std::string>();
  record.scenario = scenario.get<std::string>();
  record.seed = seed.get<std::uint64_t>();
  const nlohmann::json& g = Member(j, "g_N", metrics_path);
  if (!g.is_array() || g.size() != 3 || !g[0].is_number() || !g[1].is_number() ||
      !g[2].is_number()) {
    throw InputError(metrics_path + ": g_N: expected an array of 3 numbers, got " + g.dump());
  }
  record.g_N = Eigen::Vector3d(g[0].get<double>(), g[1].get<double>(), g[2].get<double>());

  record.resolved_config_yaml = ReadText((root / "resolved_config.yaml").string());
  record.estimate = ReadEstimateCsv((root / "estimate.csv").string());
  const fs::path truth = root / "truth.csv";
  if (fs::exists(truth, ec) && !io_detail::FirstDataLine(truth.string()).empty()) {
    record.truth = ReadTruthCsv(Table::Read(truth.string(), {Separator::kComma, kStateColumns}));
  }
  const fs::path updates = root / "updates.csv";
  if (fs::exists(updates, ec)) record.updates = ReadUpdatesCsv(updates.string());
  const fs::path errors = root / "errors.csv";
  if (fs::exists(errors, ec)) record.errors = ReadErrorsCsv(errors.string());
  const fs::path integrity = root / "integrity.csv";
  if (fs::exists(integrity, ec)) record.integrity = ReadIntegrityCsv(integrity.string());
  return record;
}

namespace {

/// Data rows of a text file (lines that are neither empty nor comments), counted line by line.
std::size_t CountDataRows(const fs::path& path) {
  std::ifstream in(path);
  std::size_t n = 0;
  std::string line;
  while (std::getline(in, line)) n += !line.empty() && line[0] != '#';
  return n;
}

/// Copies `from` to `to` keeping the comment lines, every `stride`-th data row and the last.
void CopyDecimated(const fs::path& from, const fs::path& to, std::size_t stride) {
  const std::size_t rows = CountDataRows(from);
  std::ifstream in(from);
  if (!in) throw InputError(from.string() + ": cannot open file");
  io_detail::OutputFile file(to.string());
  std::string line;
  std::size_t k = 0;
  while (std::getline(in, line)) {
    const bool data = !line.empty() && line[0] != '#';
    if (!data || k % stride == 0 || k + 1 == rows) file.stream() << line << "\n";
    k += data;
  }
  file.Close();
}

}  // namespace

RunRecord ReadRunFolderDecimated(const std::string& dir, std::size_t max_rows) {
  const fs::path root(dir);
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw InputError(dir + ": no such run folder");
  const fs::path tmp = root / ".decimated";
  fs::remove_all(tmp, ec);
  io_detail::CreateFolder(tmp.string());
  // One stride for the per-estimate files, so that their rows stay paired.
  std::size_t rows = 0;
  for (const char* name : {"estimate.csv", "truth.csv", "errors.csv"}) {
    if (fs::exists(root / name, ec)) rows = std::max(rows, CountDataRows(root / name));
  }
  const std::size_t cap = std::max<std::size_t>(max_rows, 2);
  const std::size_t stride = rows > cap ? (rows + cap - 1) / cap : 1;
  for (const char* name : {"estimate.csv", "truth.csv", "errors.csv"}) {
    if (fs::exists(root / name, ec)) CopyDecimated(root / name, tmp / name, stride);
  }
  if (fs::exists(root / "updates.csv", ec)) {
    const std::size_t n = CountDataRows(root / "updates.csv");
    CopyDecimated(root / "updates.csv", tmp / "updates.csv", n > cap ? (n + cap - 1) / cap : 1);
  }
  for (const char* name : {"metrics.json", "resolved_config.yaml", "integrity.csv"}) {
    if (fs::exists(root / name, ec)) fs::copy_file(root / name, tmp / name);
  }
  RunRecord record = ReadRunFolder(tmp.string());
  fs::remove_all(tmp, ec);
  return record;
}

// ---- single files ---------------------------------------------------------------------------

std::vector<EstimateSample> ReadEstimateFile(const std::string& path) {
  if (io_detail::FirstDataLine(path).find(',') != std::string::npos) return ReadEstimateCsv(path);
  const std::vector<PoseSample> poses = ReadTum(path);
  std::vector<TimeNs> t_ns(poses.size());
  std::vector<Eigen::Vector3d> p(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    t_ns[i] = poses[i].t_ns;
    p[i] = poses[i].p_NB;
  }
  const std::vector<Eigen::Vector3d> v = io_detail::CentralDifferenceVelocity(t_ns, p);
  std::vector<EstimateSample> out(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    out[i].t_ns = poses[i].t_ns;
    out[i].p_NB = poses[i].p_NB;
    out[i].q_BN = poses[i].q_BN;
    out[i].v_N = v[i];
    out[i].has_covariance = false;
  }
  return out;
}

std::vector<TruthSample> ReadTruthFile(const std::string& path) {
  const std::string first = io_detail::FirstDataLine(path);
  if (first.empty()) throw InputError(path + ": no data rows");
  if (first.find(',') != std::string::npos) {
    const Table table = Table::Read(path, {Separator::kComma, -1});
    if (!table.header().empty() && table.header()[0] == "t_ns") return ReadTruthCsv(table);
    return ReadEurocGroundTruth(path);
  }
  const std::vector<PoseSample> poses = ReadTum(path);
  std::vector<TimeNs> t_ns(poses.size());
  std::vector<Eigen::Vector3d> p(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    t_ns[i] = poses[i].t_ns;
    p[i] = poses[i].p_NB;
  }
  const std::vector<Eigen::Vector3d> v = io_detail::CentralDifferenceVelocity(t_ns, p);
  std::vector<TruthSample> out(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    out[i].t_ns = poses[i].t_ns;
    out[i].p_NB = poses[i].p_NB;
    out[i].q_BN = poses[i].q_BN;
    out[i].v_N = v[i];
  }
  return out;
}

}  // namespace vigil
