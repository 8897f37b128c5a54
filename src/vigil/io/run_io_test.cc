#include "vigil/io/run_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "vigil/io/io_test_util.h"
#include "vigil/io/trajectory_io.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;
using io_test::Contains;
using io_test::FreshDir;
using io_test::MessageOf;
using io_test::SharedData;
using io_test::WriteFile;

std::string FirstLine(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line;
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Matrix3d Spd(double s) {
  Eigen::Matrix3d A;
  A << 1.0, 0.1, -0.2, 0.0, 2.0, 0.3, 0.05, 0.0, 1.5;
  const Eigen::Matrix3d P = s * A * A.transpose();
  return 0.5 * (P + P.transpose());  // exactly symmetric: the file keeps the upper triangle
}

RunRecord SmallRecord() {
  RunRecord r;
  r.label = "straight_level / msckf";
  r.scenario = "straight_level";
  r.seed = 18446744073709551614ULL;
  r.resolved_config_yaml = "run:\n  seed: 7  # simulator seed\n";
  for (int i = 0; i < 6; ++i) {
    const TimeNs t_ns = 50'000'000LL * i + 3;
    TruthSample s;
    s.t_ns = t_ns;
    s.p_NB = Eigen::Vector3d(25.0 * i / 20.0, 1.0 / 3.0, -150.0);
    s.q_BN = Eigen::Quaterniond(Eigen::AngleAxisd(0.02 * i, Eigen::Vector3d(0, 0.6, 0.8)));
    s.v_N = Eigen::Vector3d(25.0, 0.0, 0.1 * i);
    s.beta_a = Eigen::Vector3d(0.5, -0.4, 0.4);
    s.beta_w = Eigen::Vector3d(0.04, -0.05, -0.05);
    r.truth.push_back(s);

    EstimateSample e;
    e.t_ns = t_ns;
    e.p_NB = s.p_NB + Eigen::Vector3d(0.01, -0.02, 0.03) * i;
    e.q_BN = s.q_BN;
    e.v_N = s.v_N * 1.001;
    e.beta_a = s.beta_a * 0.9;
    e.beta_w = s.beta_w * 1.1;
    e.P_p = Spd(0.01 * (i + 1));
    e.P_theta = Spd(1e-6);
    e.P_v_N = Spd(1e-3);
    e.sigma_beta_a = Eigen::Vector3d(0.1, 0.2, 0.3);
    e.sigma_beta_w = Eigen::Vector3d(1e-3, 2e-3, 3e-3);
    e.has_covariance = i != 2;
    if (!e.has_covariance) {  // what a reader without covariance gives
      e.P_p.setZero();
      e.P_theta.setZero();
      e.P_v_N.setZero();
      e.sigma_beta_a.setZero();
      e.sigma_beta_w.setZero();
    }
    r.estimate.push_back(e);

    ErrorSample err;
    err.t_ns = t_ns;
    err.d_m = 1.25 * i;
    err.e2d_m = 0.01 * i;
    err.drift_pct = i == 0 ? kNaN : 100.0 * err.e2d_m / err.d_m;
    err.err_p_N = e.p_NB - s.p_NB;
    err.err_v_N = e.v_N - s.v_N;
    err.err_theta_B = Eigen::Vector3d(1e-4, -2e-4, 3e-4);
    err.sigma_p_N = Eigen::Vector3d(0.1, 0.1, 0.2);
    err.sigma_v_N = Eigen::Vector3d(0.01, 0.01, 0.02);
    err.sigma_theta_B = Eigen::Vector3d(1e-3, 1e-3, 2e-3);
    err.nees_pos = 2.5;
    err.nees_att = i == 2 ? kNaN : 3.5;
    r.errors.push_back(err);
  }
  UpdateReport gps;
  gps.t_ns = 3;
  gps.kind = MeasurementKind::kGpsPosition;
  gps.innovation = Eigen::Vector3d(0.1, -0.2, 0.3);
  gps.S = Eigen::Vector3d(0.1, 0.2, 0.3).asDiagonal();
  gps.nis = 0.91;
  gps.dof = 3;
  gps.gate = 21.1075;
  gps.accepted = true;
  r.updates.push_back(gps);
  UpdateReport cam;
  cam.t_ns = 3;  // same instant as the fix: allowed
  cam.kind = MeasurementKind::kCamera;
  cam.innovation = Eigen::Vector2d(1.5, -0.5);
  cam.S = Eigen::Vector2d(2.0, 3.0).asDiagonal();
  cam.nis = 1.2;
  cam.dof = 2;
  cam.gate = kInf;
  cam.accepted = true;
  r.updates.push_back(cam);
  UpdateReport bad;
  bad.t_ns = 100'000'003;
  bad.kind = MeasurementKind::kGpsVelocity;
  bad.nis = kNaN;
  bad.dof = 3;
  bad.gate = 16.27;
  bad.accepted = false;
  bad.reason = "non-finite input";
  r.updates.push_back(bad);

  r.metrics.flight_s = 0.25;
  r.metrics.distance_m = 6.25;
  r.metrics.gps_loss_t_s = kNaN;
  r.metrics.drift_pct_final = 0.1 + 0.2;
  r.metrics.drift_pct_from_gps_loss = kNaN;
  r.metrics.e2d_final_m = 0.05;
  r.metrics.ate_m = 1.0 / 7.0;
  r.metrics.gps_fixes_accepted = 2;
  r.metrics.gps_fixes_rejected = 1;
  r.metrics.realtime_factor = 123.5;
  return r;
}

/// Equal, or both NaN.
void ExpectSame(double a, double b) {
  if (std::isnan(b)) {
    EXPECT_TRUE(std::isnan(a)) << a;
  } else {
    EXPECT_EQ(a, b);
  }
}
void ExpectSame(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.cols(), b.cols());
  for (Eigen::Index i = 0; i < a.size(); ++i) ExpectSame(a.data()[i], b.data()[i]);
}

void ExpectSameMetrics(const Metrics& a, const Metrics& b) {
  ExpectSame(a.flight_s, b.flight_s);
  ExpectSame(a.distance_m, b.distance_m);
  ExpectSame(a.gps_loss_t_s, b.gps_loss_t_s);
  ExpectSame(a.drift_pct_final, b.drift_pct_final);
  ExpectSame(a.drift_pct_from_gps_loss, b.drift_pct_from_gps_loss);
  ExpectSame(a.e2d_final_m, b.e2d_final_m);
  ExpectSame(a.e2d_max_m, b.e2d_max_m);
  ExpectSame(a.e3d_final_m, b.e3d_final_m);
  ExpectSame(a.ate_m, b.ate_m);
  ExpectSame(a.rpe_100m_m, b.rpe_100m_m);
  ExpectSame(a.nees_pos_mean, b.nees_pos_mean);
  ExpectSame(a.nees_att_mean, b.nees_att_mean);
  ExpectSame(a.nis_gps_mean, b.nis_gps_mean);
  EXPECT_EQ(a.gps_fixes_accepted, b.gps_fixes_accepted);
  EXPECT_EQ(a.gps_fixes_rejected, b.gps_fixes_rejected);
  ExpectSame(a.wall_s, b.wall_s);
  ExpectSame(a.realtime_factor, b.realtime_factor);
}

void ExpectSameState(const EstimateSample& a, const EstimateSample& b) {
  EXPECT_EQ(a.t_ns, b.t_ns);
  EXPECT_EQ(a.p_NB, b.p_NB);
  EXPECT_LE(a.q_BN.angularDistance(b.q_BN), 1e-15);
  EXPECT_EQ(a.v_N, b.v_N);
  EXPECT_EQ(a.beta_a, b.beta_a);
  EXPECT_EQ(a.beta_w, b.beta_w);
  EXPECT_EQ(a.has_covariance, b.has_covariance);
  EXPECT_EQ(a.P_p, b.P_p);
  EXPECT_EQ(a.P_theta, b.P_theta);
  EXPECT_EQ(a.P_v_N, b.P_v_N);
  EXPECT_EQ(a.sigma_beta_a, b.sigma_beta_a);
  EXPECT_EQ(a.sigma_beta_w, b.sigma_beta_w);
}

TEST(RunFolder, WriteThenReadRoundTrips) {
  const std::string dir = FreshDir("run_roundtrip") + "/nested/run";
  RunRecord r = SmallRecord();
  r.aux_final = {{"wind", {3.5, -1.25}, {0.5, 0.75}}, {"baro_scale", {0.02}, {0.01}}};
  r.onboard.samples = 12;
  r.onboard.rms_h_m = 1.5;
  r.onboard.rms_v_m = 2.5;
  r.onboard.rms_yaw_deg = 3.25;
  r.onboard.mean_yaw_deg = -0.5;
  WriteRunFolder(r, dir);
  for (const char* f : {"trajectory.tum", "estimate.csv", "truth.csv", "updates.csv", "errors.csv",
                        "metrics.json", "resolved_config.yaml"}) {
    EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  }
  const RunRecord b = ReadRunFolder(dir);
  EXPECT_EQ(b.label, r.label);
  EXPECT_EQ(b.scenario, r.scenario);
  EXPECT_EQ(b.seed, r.seed);
  EXPECT_EQ(b.resolved_config_yaml, r.resolved_config_yaml);
  ASSERT_EQ(b.estimate.size(), r.estimate.size());
  for (std::size_t i = 0; i < r.estimate.size(); ++i) ExpectSameState(b.estimate[i], r.estimate[i]);
  ASSERT_EQ(b.truth.size(), r.truth.size());
  for (std::size_t i = 0; i < r.truth.size(); ++i) {
    EXPECT_EQ(b.truth[i].t_ns, r.truth[i].t_ns);
    EXPECT_EQ(b.truth[i].p_NB, r.truth[i].p_NB);
    EXPECT_LE(b.truth[i].q_BN.angularDistance(r.truth[i].q_BN), 1e-15);
    EXPECT_EQ(b.truth[i].v_N, r.truth[i].v_N);
    EXPECT_EQ(b.truth[i].beta_a, r.truth[i].beta_a);
    EXPECT_EQ(b.truth[i].beta_w, r.truth[i].beta_w);
  }
  ASSERT_EQ(b.updates.size(), r.updates.size());
  for (std::size_t i = 0; i < r.updates.size(); ++i) {
    const UpdateReport& x = b.updates[i];
    const UpdateReport& y = r.updates[i];
    EXPECT_EQ(x.t_ns, y.t_ns);
    EXPECT_EQ(x.kind, y.kind);
    EXPECT_EQ(x.dof, y.dof);
    ExpectSame(x.nis, y.nis);
    ExpectSame(x.gate, y.gate);
    EXPECT_EQ(x.accepted, y.accepted);
    EXPECT_EQ(x.reason, y.reason);
    ExpectSame(x.innovation, y.innovation);
    ExpectSame(x.S, y.S);
  }
  ASSERT_EQ(b.errors.size(), r.errors.size());
  for (std::size_t i = 0; i < r.errors.size(); ++i) {
    const ErrorSample& x = b.errors[i];
    const ErrorSample& y = r.errors[i];
    EXPECT_EQ(x.t_ns, y.t_ns);
    ExpectSame(x.d_m, y.d_m);
    ExpectSame(x.e2d_m, y.e2d_m);
    ExpectSame(x.drift_pct, y.drift_pct);
    ExpectSame(x.err_p_N, y.err_p_N);
    ExpectSame(x.err_v_N, y.err_v_N);
    ExpectSame(x.err_theta_B, y.err_theta_B);
    ExpectSame(x.sigma_p_N, y.sigma_p_N);
    ExpectSame(x.sigma_v_N, y.sigma_v_N);
    ExpectSame(x.sigma_theta_B, y.sigma_theta_B);
    ExpectSame(x.nees_pos, y.nees_pos);
    ExpectSame(x.nees_att, y.nees_att);
  }
  ExpectSameMetrics(b.metrics, r.metrics);
  ASSERT_EQ(b.aux_final.size(), 2u);  // by name: JSON objects are ordered by key
  EXPECT_EQ(b.aux_final[0].name, "baro_scale");
  EXPECT_EQ(b.aux_final[0].value, r.aux_final[1].value);
  EXPECT_EQ(b.aux_final[1].name, "wind");
  EXPECT_EQ(b.aux_final[1].value, r.aux_final[0].value);
  EXPECT_EQ(b.aux_final[1].sigma, r.aux_final[0].sigma);
  EXPECT_EQ(b.onboard.samples, 12);
  EXPECT_EQ(b.onboard.rms_yaw_deg, 3.25);
  EXPECT_EQ(b.onboard.mean_yaw_deg, -0.5);
  // The TUM trajectory holds the estimate poses.
  const std::vector<PoseSample> tum = ReadTum(dir + "/trajectory.tum");
  ASSERT_EQ(tum.size(), r.estimate.size());
  EXPECT_EQ(tum[4].t_ns, r.estimate[4].t_ns);
}

TEST(RunFolder, FilesAreSelfDescribing) {
  const std::string dir = FreshDir("run_headers");
  WriteRunFolder(SmallRecord(), dir);
  const std::string estimate = FirstLine(dir + "/estimate.csv");
  EXPECT_TRUE(Contains(estimate,
                       "#t_ns,p_NB_x_m,p_NB_y_m,p_NB_z_m,q_BN_w,q_BN_x,q_BN_y,q_BN_z,"
                       "v_N_x_mps,"))
      << estimate;
  EXPECT_TRUE(Contains(estimate,
                       "P_p_xx_m2,P_p_xy_m2,P_p_xz_m2,P_p_yy_m2,P_p_yz_m2,P_p_zz_m2,"
                       "P_theta_xx_rad2"));
  EXPECT_TRUE(Contains(estimate, "P_v_zz_m2ps2,sigma_beta_a_x_mps2"));
  EXPECT_TRUE(Contains(estimate, "sigma_beta_w_z_rps"));
  EXPECT_EQ(FirstLine(dir + "/updates.csv"),
            "#t_ns,kind,dof,nis,gate,accepted,reason,innovation_0,innovation_1,innovation_2,S_00,"
            "S_11,S_22");
  std::ifstream in(dir + "/updates.csv");
  std::string line;
  std::getline(in, line);
  std::getline(in, line);
  std::getline(in, line);
  EXPECT_EQ(line, "3,camera,2,1.2,inf,1,,1.5,-0.5,,2,3,");
  std::ifstream metrics(dir + "/metrics.json");
  const nlohmann::json j = nlohmann::json::parse(metrics);
  EXPECT_TRUE(j.at("gps_loss_t_s").is_null());
  EXPECT_EQ(j.at("seed").get<std::uint64_t>(), 18446744073709551614ULL);
}

TEST(RunFolder, OptionalFilesMayBeAbsentOrEmpty) {
  const std::string dir = FreshDir("run_optional");
  RunRecord r = SmallRecord();
  r.updates.clear();  // written as a header-only file
  WriteRunFolder(r, dir);
  fs::remove(dir + "/truth.csv");
  fs::remove(dir + "/errors.csv");
  const RunRecord b = ReadRunFolder(dir);
  EXPECT_TRUE(b.truth.empty());
  EXPECT_TRUE(b.errors.empty());
  EXPECT_TRUE(b.updates.empty());
  EXPECT_EQ(b.estimate.size(), r.estimate.size());
}

TEST(RunFolder, MissingFolderAndRequiredFilesAreNamed) {
  const std::string dir = FreshDir("run_missing");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRunFolder(dir + "/none"); }), dir + "/none: no such"));
  WriteRunFolder(SmallRecord(), dir);
  fs::remove(dir + "/estimate.csv");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRunFolder(dir); }), dir + "/estimate.csv: cannot open"));
}

TEST(RunFolder, MalformedRowsAreRejectedWithFileAndLine) {
  const std::string dir = FreshDir("run_bad");
  WriteRunFolder(SmallRecord(), dir);
  const std::string updates = dir + "/updates.csv";
  WriteFile(updates,
            "#t_ns,kind,dof,nis,gate,accepted,reason,innovation_0,innovation_1,innovation_2,S_00,"
            "S_11,S_22\n5,lidar,3,1,2,1,,0,0,0,1,1,1\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRunFolder(dir); }),
                       updates + ":2: column 2: unknown measurement kind 'lidar'"));
  WriteFile(updates,
            "#t_ns,kind,dof,nis,gate,accepted,reason,innovation_0,innovation_1,innovation_2,S_00,"
            "S_11,S_22\n5,camera,3,1,2,yes,,0,0,0,1,1,1\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRunFolder(dir); }), updates + ":2: column 6"));
  WriteFile(updates, "#t,k\n5,camera\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRunFolder(dir); }), updates + ":2: expected 13"));
  fs::remove(updates);

  const std::string estimate = dir + "/estimate.csv";
  WriteRunFolder(SmallRecord(), dir);
  std::ifstream in(estimate);
  std::string header, row1, row2;
  std::getline(in, header);
  std::getline(in, row1);
  std::getline(in, row2);
  in.close();
  WriteFile(estimate, header + "\n" + row2 + "\n" + row1 + "\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRunFolder(dir); }), estimate + ":3: timestamp 3 goes "
                                                                          "back"));
  WriteFile(estimate, "#t_ns,px\n" + row1 + "\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRunFolder(dir); }), estimate + ": unexpected header"));
  // Covariance present for some fields only.
  WriteFile(estimate, header + "\n" + row1.substr(0, row1.rfind(',')) + ",\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadRunFolder(dir); }),
                       estimate + ":2: covariance columns must be all present or all empty"));
}

TEST(RunFolder, BadMetricsJsonIsNamed) {
  const std::string dir = FreshDir("run_bad_json");
  WriteRunFolder(SmallRecord(), dir);
  WriteFile(dir + "/metrics.json", "{\"flight_s\": 1,\n");
  EXPECT_TRUE(
      Contains(MessageOf([&] { ReadRunFolder(dir); }), dir + "/metrics.json: invalid JSON"));
}

TEST(Metrics, JsonRoundTripWithNullForNaN) {
  const Metrics m = SmallRecord().metrics;
  const nlohmann::json j = MetricsToJson(m);
  EXPECT_TRUE(j.at("gps_loss_t_s").is_null());
  EXPECT_EQ(j.at("gps_fixes_accepted").get<int>(), 2);
  // 17 + 14 timing, consistency, feature and landmark counts + 4 integrity + 4 monitor health
  // + 9 of the Navigator (init_source, eval_alignment, status_final, diverged_at_s,
  // diverged_cause, nav_reinits, gps_fixes_late, imu_refused, zupt_updates) + 8 air-data counts
  // + 3 ground-row counts + 4 of the map fixes (e2d_rms_after_gps_loss_m, map_fixes_accepted,
  // map_fixes_rejected, map_nis_mean) + 15 of the back end (backend, backend_ate_m,
  // filter_ate_m, backend_ate_outage_m, filter_ate_outage_m, live_step_max_m, filter_step_max_m,
  // backend_resets, backend_keyframes, backend_fixes, backend_window_max,
  // backend_imu_links_missing, backend_solve_ms_mean, backend_solve_ms_p99,
  // backend_ms_per_keyframe)
  EXPECT_EQ(j.size(), 78u);
  EXPECT_EQ(j.at("backend").get<std::string>(), "off");
  EXPECT_TRUE(j.at("backend_ate_outage_m").is_null());
  for (const char* key :
       {"init_source", "eval_alignment", "status_final", "diverged_at_s", "diverged_cause",
        "nav_reinits", "gps_fixes_late", "imu_refused", "zupt_updates", "baro_updates_accepted",
        "baro_updates_rejected", "airspeed_updates_accepted", "airspeed_updates_rejected",
        "mag_updates_accepted", "mag_updates_rejected", "e2d_rms_after_gps_loss_m",
        "map_fixes_accepted", "map_fixes_rejected", "map_nis_mean"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  ExpectSameMetrics(MetricsFromJson(nlohmann::json::parse(j.dump())), m);
}

TEST(Metrics, FromJsonIsStrict) {
  nlohmann::json j = MetricsToJson(Metrics{});
  nlohmann::json extra = j;
  extra["ate"] = 1.0;
  EXPECT_TRUE(
      Contains(MessageOf([&] { MetricsFromJson(extra, "m.json"); }), "m.json: unknown key 'ate'"));
  nlohmann::json missing = j;
  missing.erase("wall_s");
  EXPECT_TRUE(Contains(MessageOf([&] { MetricsFromJson(missing, "m.json"); }),
                       "m.json: missing key 'wall_s'"));
  nlohmann::json typed = j;
  typed["gps_fixes_rejected"] = 1.5;
  EXPECT_TRUE(Contains(MessageOf([&] { MetricsFromJson(typed, "m.json"); }),
                       "m.json: gps_fixes_rejected: expected an integer"));
  typed = j;
  typed["ate_m"] = "small";
  EXPECT_TRUE(Contains(MessageOf([&] { MetricsFromJson(typed, "m.json"); }),
                       "m.json: ate_m: expected a number or null"));
}

TEST(EstimateFile, ReadsEstimateCsvAndTum) {
  const std::string dir = FreshDir("estimate_file");
  const RunRecord r = SmallRecord();
  WriteRunFolder(r, dir);
  const auto csv = ReadEstimateFile(dir + "/estimate.csv");
  ASSERT_EQ(csv.size(), r.estimate.size());
  EXPECT_TRUE(csv[0].has_covariance);
  EXPECT_FALSE(csv[2].has_covariance);
  // A TUM file: no covariance, velocity from central differences (constant here).
  std::vector<PoseSample> poses;
  poses.reserve(5);
  for (int i = 0; i < 5; ++i) {
    poses.push_back({i * 250'000'000LL, Eigen::Vector3d(2.0 * i, -1.0 * i, 0.5),
                     Eigen::Quaterniond::Identity()});
  }
  WriteTum(dir + "/e.tum", poses);
  const auto tum = ReadEstimateFile(dir + "/e.tum");
  ASSERT_EQ(tum.size(), 5u);
  EXPECT_FALSE(tum[0].has_covariance);
  for (const auto& e : tum) EXPECT_LE((e.v_N - Eigen::Vector3d(8.0, -4.0, 0.0)).norm(), 1e-9);
}

TEST(TruthFile, ReadsTruthCsvEurocAndTum) {
  const std::string dir = FreshDir("truth_file");
  const RunRecord r = SmallRecord();
  WriteRunFolder(r, dir);
  const auto truth_csv = ReadTruthFile(dir + "/truth.csv");
  ASSERT_EQ(truth_csv.size(), r.truth.size());
  EXPECT_EQ(truth_csv[3].beta_a, r.truth[3].beta_a);  // truth.csv has beta_a before beta_w
  WriteEurocGroundTruth(dir + "/gt.csv", r.truth);
  const auto euroc = ReadTruthFile(dir + "/gt.csv");
  ASSERT_EQ(euroc.size(), r.truth.size());
  EXPECT_EQ(euroc[3].beta_a, r.truth[3].beta_a);
  EXPECT_EQ(euroc[3].beta_w, r.truth[3].beta_w);
  const auto tum = ReadTruthFile(dir + "/trajectory.tum");
  ASSERT_EQ(tum.size(), r.estimate.size());
  const double dt = ToSeconds(r.estimate[2].t_ns - r.estimate[0].t_ns);
  const Eigen::Vector3d v1 = (tum[2].p_NB - tum[0].p_NB) / dt;
  EXPECT_LE((tum[1].v_N - v1).norm(), 1e-12);
}

TEST(RealData, TruthFileReadsEurocGroundTruth) {
  const std::string path = SharedData("euroc_v101_micro/mav0/state_groundtruth_estimate0/data.csv");
  if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const auto truth = ReadTruthFile(path);
  EXPECT_EQ(truth.size(), 2895u);
  EXPECT_EQ(truth.front().beta_a, Eigen::Vector3d(-0.0180115, 0.0659796, 0.0309774));
}

}  // namespace
}  // namespace vigil
