// The from_file scenario on a real aerial trajectory (UZH-FPV outdoor forward 1, TUM format,
// 500 Hz, 42.6 s): the smoothing spline must pass close to every raw pose. Lives in vigil_io_tests
// because it reads the file with the io module's Table.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "vigil/core/so3.h"
#include "vigil/core/units.h"
#include "vigil/io/csv.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

constexpr char kFile[] = VIGIL_SHARED_DATA_DIR "/trajectories/uzhfpv_outdoor_forward_1.txt";

// TUM rows "t x y z qx qy qz qw"; the quaternion is the body-to-world rotation q_NB.
std::vector<PoseSample> ReadTum(const std::string& path) {
  TableReadOptions options;
  options.separator = Separator::kWhitespace;
  options.expected_columns = 8;
  const Table table = Table::Read(path, options);
  std::vector<PoseSample> poses(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    poses[r].t_ns = FromSeconds(table.Double(r, 0));
    poses[r].p_NB = Eigen::Vector3d(table.Double(r, 1), table.Double(r, 2), table.Double(r, 3));
    const Eigen::Quaterniond q_NB(table.Double(r, 7), table.Double(r, 4), table.Double(r, 5),
                                  table.Double(r, 6));
    poses[r].q_BN = q_NB.normalized().conjugate();
  }
  return poses;
}

TEST(SimFromFile, SplineThroughTheUzhFpvFlightPassesCloseToEveryRawPose) {
  if (!std::filesystem::exists(kFile)) GTEST_SKIP() << "shared data file missing: " << kFile;
  const std::vector<PoseSample> poses = ReadTum(kFile);
  ASSERT_GT(poses.size(), 20000u);
  SimOptions options;
  options.scenario = "from_file";
  options.g_N = Eigen::Vector3d(0.0, 0.0, -9.81);  // the file's world frame is z-up
  const auto trajectory = MakeTrajectory(options, poses);
  EXPECT_NEAR(trajectory->duration_s(), 42.6, 0.1);

  double max_position_m = 0.0, sum_sq_position = 0.0, max_attitude_rad = 0.0, max_speed = 0.0;
  for (const PoseSample& pose : poses) {
    const KinematicState x = trajectory->At(ToSeconds(pose.t_ns - poses.front().t_ns));
    const double e = (x.p_N - pose.p_NB).norm();
    max_position_m = std::max(max_position_m, e);
    sum_sq_position += e * e;
    const Eigen::Matrix3d R_NB_file = pose.q_BN.toRotationMatrix().transpose();
    max_attitude_rad = std::max(max_attitude_rad, Log(R_NB_file.transpose() * x.R_NB).norm());
    max_speed = std::max(max_speed, x.v_N.norm());
  }
  const double rms_position_m = std::sqrt(sum_sq_position / poses.size());
  // 0.1 s knots against motion of a few Hz: the fit should stay within a centimetre and half a
  // degree of the motion-capture poses.
  EXPECT_LT(rms_position_m, 0.005);
  EXPECT_LT(max_position_m, 0.02);
  EXPECT_LT(max_attitude_rad, 0.5 * kDegToRad);
  // The README describes the flight as "up to ~8 m/s".
  EXPECT_GT(max_speed, 5.0);
  EXPECT_LT(max_speed, 12.0);
}

}  // namespace
}  // namespace vigil
