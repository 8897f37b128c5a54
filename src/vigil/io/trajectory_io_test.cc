#include "vigil/io/trajectory_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "vigil/io/io_test_util.h"

namespace vigil {
namespace {

using io_test::Contains;
using io_test::FreshDir;
using io_test::MessageOf;
using io_test::SharedData;
using io_test::WriteFile;

std::vector<PoseSample> SomePoses() {
  std::vector<PoseSample> poses;
  for (int i = 0; i < 20; ++i) {
    PoseSample s;
    s.t_ns = 1403715273262142976LL + i * 5'000'001LL;
    s.p_NB = Eigen::Vector3d(0.1 * i, -2.0 + 0.37 * i, 150.0 - 0.01 * i * i);
    s.q_BN = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(1, 2, 3).normalized()));
    poses.push_back(s);
  }
  return poses;
}

double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

TEST(Tum, WriteThenReadKeepsTimesExactlyAndPosesToWrittenDigits) {
  const std::string path = FreshDir("tum_roundtrip") + "/t.tum";
  const std::vector<PoseSample> poses = SomePoses();
  WriteTum(path, poses);
  const std::vector<PoseSample> back = ReadTum(path);
  ASSERT_EQ(back.size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(back[i].t_ns, poses[i].t_ns);
    EXPECT_LE((back[i].p_NB - poses[i].p_NB).cwiseAbs().maxCoeff(), 0.5e-6);
    EXPECT_LE(AngleBetween(back[i].q_BN, poses[i].q_BN), 4e-9);
  }
}

TEST(Tum, QuaternionIsBodyToWorldAndTimeIsExact) {
  // q_NB for a +90° yaw: the body x axis points along world y.
  const double h = std::sqrt(0.5);
  const std::string path = WriteFile(FreshDir("tum_convention") + "/t.tum",
                                     "# t x y z qx qy qz qw\n1305031102.175304 1 2 3 0 0 " +
                                         std::to_string(h) + " " + std::to_string(h) + "\n");
  const std::vector<PoseSample> poses = ReadTum(path);
  ASSERT_EQ(poses.size(), 1u);
  EXPECT_EQ(poses[0].t_ns, 1305031102175304000LL);
  EXPECT_EQ(poses[0].p_NB, Eigen::Vector3d(1, 2, 3));
  const Eigen::Vector3d x_B_in_N = poses[0].q_BN.conjugate() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR((x_B_in_N - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-6);
}

TEST(Tum, TruncatedRowNamesFileAndLine) {
  const std::string path =
      WriteFile(FreshDir("tum_trunc") + "/t.tum", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n");
  const std::string msg = MessageOf([&] { ReadTum(path); });
  EXPECT_TRUE(Contains(msg, path + ":2: expected 8 columns, found 7")) << msg;
}

TEST(Tum, ExtraColumnsAreIgnoredAndTooFewNamed) {
  // OpenVINS-style files append columns after the eight of TUM.
  const std::string path =
      WriteFile(FreshDir("tum_extra") + "/t.tum", "0 1 2 3 0 0 0 1 9 9 9\n1 4 5 6 0 0 0 1 9 9 9\n");
  const std::vector<PoseSample> poses = ReadTum(path);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[1].p_NB, Eigen::Vector3d(4, 5, 6));
  const std::string few = WriteFile(FreshDir("tum_few") + "/t.tum", "0 1 2 3 0 0 1\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadTum(few); }), few + ":1: a TUM pose needs 8 columns"));
}

TEST(Tum, MalformedNumberNamesFileLineAndColumn) {
  const std::string path =
      WriteFile(FreshDir("tum_malformed") + "/t.tum", "0 0 0 0 0 0 0 1\n1 0 0x 0 0 0 0 1\n");
  const std::string msg = MessageOf([&] { ReadTum(path); });
  EXPECT_TRUE(Contains(msg, path + ":2: column 3: '0x' is not a number")) << msg;
}

TEST(Tum, MalformedTimeNamesFileLineAndColumn) {
  const std::string path = WriteFile(FreshDir("tum_bad_time") + "/t.tum", "1.2.3 0 0 0 0 0 0 1\n");
  const std::string msg = MessageOf([&] { ReadTum(path); });
  EXPECT_TRUE(Contains(msg, path + ":1: column 1: '1.2.3'")) << msg;
}

TEST(Tum, NanAndInfiniteSamplesAreRejected) {
  const std::string dir = FreshDir("tum_nonfinite");
  const std::string a = WriteFile(dir + "/nan.tum", "0 0 0 0 0 0 0 1\n1 nan 0 0 0 0 0 1\n");
  const std::string b = WriteFile(dir + "/inf.tum", "0 0 0 0 0 0 0 1\n1 0 0 -inf 0 0 0 1\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadTum(a); }), a + ":2: column 2: non-finite"));
  EXPECT_TRUE(Contains(MessageOf([&] { ReadTum(b); }), b + ":2: column 4: non-finite"));
}

TEST(Tum, NonMonotonicAndDuplicateTimesAreRejected) {
  const std::string dir = FreshDir("tum_order");
  const std::string back = WriteFile(dir + "/back.tum", "0.5 0 0 0 0 0 0 1\n0.4 0 0 0 0 0 0 1\n");
  const std::string dup =
      WriteFile(dir + "/dup.tum", "0.5 0 0 0 0 0 0 1\n\n0.500000000 0 0 0 0 0 0 1\n");
  EXPECT_TRUE(
      Contains(MessageOf([&] { ReadTum(back); }), back + ":2: timestamp 400000000 goes back"));
  EXPECT_TRUE(
      Contains(MessageOf([&] { ReadTum(dup); }), dup + ":3: timestamp 500000000 duplicates"));
}

TEST(Tum, ZeroAndNonUnitQuaternionsAreRejected) {
  const std::string dir = FreshDir("tum_quat");
  const std::string zero = WriteFile(dir + "/zero.tum", "0 0 0 0 0 0 0 0\n");
  const std::string big = WriteFile(dir + "/big.tum", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1.01\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadTum(zero); }), zero + ":1: quaternion norm 0"));
  EXPECT_TRUE(Contains(MessageOf([&] { ReadTum(big); }), big + ":2: quaternion norm 1.01"));
}

TEST(Tum, SlightlyNonUnitQuaternionIsNormalized) {
  const std::string path = WriteFile(FreshDir("tum_norm") + "/t.tum", "0 0 0 0 0 0 0 1.0005\n");
  EXPECT_DOUBLE_EQ(ReadTum(path)[0].q_BN.norm(), 1.0);
}

TEST(Tum, MissingFileIsNamed) {
  const std::string path = FreshDir("tum_missing") + "/absent.tum";
  EXPECT_TRUE(Contains(MessageOf([&] { ReadTum(path); }), path + ": cannot open"));
  EXPECT_TRUE(Contains(MessageOf([&] { ReadPoseFile(path, TrajectoryFileFormat::kAuto); }),
                       path + ": cannot open"));
}

TEST(EurocGroundTruth, WriteThenReadIsExact) {
  std::vector<TruthSample> truth;
  for (const PoseSample& p : SomePoses()) {
    TruthSample s;
    s.t_ns = p.t_ns;
    s.p_NB = p.p_NB;
    s.q_BN = p.q_BN;
    s.v_N = Eigen::Vector3d(1.0 / 3.0, -0.1, 2e-9) * static_cast<double>(p.t_ns % 7);
    s.beta_a = Eigen::Vector3d(0.5, -0.4, 0.4);
    s.beta_w = Eigen::Vector3d(0.04, -0.05, -0.05);
    truth.push_back(s);
  }
  const std::string path = FreshDir("euroc_gt_roundtrip") + "/data.csv";
  WriteEurocGroundTruth(path, truth);
  const std::vector<TruthSample> back = ReadEurocGroundTruth(path);
  ASSERT_EQ(back.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    EXPECT_EQ(back[i].t_ns, truth[i].t_ns);
    EXPECT_EQ(back[i].p_NB, truth[i].p_NB);
    EXPECT_LE(AngleBetween(back[i].q_BN, truth[i].q_BN), 1e-15);
    EXPECT_EQ(back[i].v_N, truth[i].v_N);
    EXPECT_EQ(back[i].beta_a, truth[i].beta_a);
    EXPECT_EQ(back[i].beta_w, truth[i].beta_w);
  }
}

TEST(EurocGroundTruth, ColumnOrderAndQuaternionConvention) {
  // q_RS (w first) is body -> world; then v, gyro bias, accelerometer bias.
  const double h = std::sqrt(0.5);
  const std::string path = WriteFile(
      FreshDir("euroc_gt_columns") + "/data.csv",
      "#timestamp,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bwx,bwy,bwz,bax,bay,baz\n"
      "100,1,2,3," +
          std::to_string(h) + ",0,0," + std::to_string(h) + ",4,5,6,0.1,0.2,0.3,0.4,0.5,0.6\n");
  const TruthSample s = ReadEurocGroundTruth(path).at(0);
  EXPECT_EQ(s.t_ns, 100);
  EXPECT_EQ(s.p_NB, Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR((s.q_BN.conjugate() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(),
              0.0, 1e-6);
  EXPECT_EQ(s.v_N, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(s.beta_w, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(s.beta_a, Eigen::Vector3d(0.4, 0.5, 0.6));
}

TEST(EurocGroundTruth, EightColumnVariantDerivesVelocity) {
  const std::string path = WriteFile(FreshDir("euroc_gt_8") + "/data.csv",
                                     "0,0,0,0,1,0,0,0\n"
                                     "500000000,1,0,0,1,0,0,0\n"
                                     "1000000000,2,-1,0,1,0,0,0\n");
  const std::vector<TruthSample> t = ReadEurocGroundTruth(path);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].v_N, Eigen::Vector3d(2, 0, 0));
  EXPECT_EQ(t[1].v_N, Eigen::Vector3d(2, -1, 0));
  EXPECT_EQ(t[2].v_N, Eigen::Vector3d(2, -2, 0));
  EXPECT_EQ(t[1].beta_a, Eigen::Vector3d::Zero());
}

TEST(EurocGroundTruth, WrongColumnCountAndNonMonotonicTimeAreRejected) {
  const std::string dir = FreshDir("euroc_gt_bad");
  const std::string cols = WriteFile(dir + "/cols.csv", "0,0,0,0,1,0,0,0,1\n");
  const std::string order = WriteFile(dir + "/order.csv", "#t\n5,0,0,0,1,0,0,0\n4,0,0,0,1,0,0,0\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadEurocGroundTruth(cols); }), cols + ":1: EuRoC ground "
                                                                              "truth needs 17"));
  EXPECT_TRUE(Contains(MessageOf([&] { ReadEurocGroundTruth(order); }), order + ":3: timestamp 4"));
}

TEST(PoseFile, AutoDetectsTumAndEuroc) {
  const std::string dir = FreshDir("posefile_auto");
  const std::vector<PoseSample> poses = SomePoses();
  WriteTum(dir + "/a.tum", poses);
  std::vector<TruthSample> truth(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    truth[i].t_ns = poses[i].t_ns;
    truth[i].p_NB = poses[i].p_NB;
    truth[i].q_BN = poses[i].q_BN;
  }
  WriteEurocGroundTruth(dir + "/b.csv", truth);
  const auto tum = ReadPoseFile(dir + "/a.tum", TrajectoryFileFormat::kAuto);
  const auto euroc = ReadPoseFile(dir + "/b.csv", TrajectoryFileFormat::kAuto);
  ASSERT_EQ(tum.size(), poses.size());
  ASSERT_EQ(euroc.size(), poses.size());
  EXPECT_EQ(euroc[3].p_NB, poses[3].p_NB);
  EXPECT_EQ(tum[3].t_ns, poses[3].t_ns);
  EXPECT_EQ(ReadPoseFile(dir + "/b.csv", TrajectoryFileFormat::kEuroc).size(), poses.size());
  // Forcing the wrong format fails on the first row instead of guessing.
  EXPECT_TRUE(Contains(MessageOf([&] { ReadPoseFile(dir + "/b.csv", TrajectoryFileFormat::kTum); }),
                       dir + "/b.csv:2"));
}

TEST(RealData, ReadsUzhFpvTumTrajectory) {
  const std::string path = SharedData("trajectories/uzhfpv_outdoor_forward_1.txt");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const std::vector<PoseSample> poses = ReadPoseFile(path, TrajectoryFileFormat::kAuto);
  ASSERT_EQ(poses.size(), 21300u);
  EXPECT_EQ(poses.front().t_ns, 552459880000LL);
  EXPECT_EQ(poses.back().t_ns, 595057880000LL);
  EXPECT_EQ(poses.front().p_NB, Eigen::Vector3d(-1.230923, -5.988198, -0.347029));
  // File quaternion (x y z w) = q_NB = conj(q_BN).
  EXPECT_NEAR(poses.front().q_BN.w(), 0.427013, 1e-6);
  EXPECT_NEAR(poses.front().q_BN.z(), 0.900696, 1e-6);
}

TEST(RealData, ReadsEurocGroundTruth) {
  const std::string path = SharedData("euroc_v101_micro/mav0/state_groundtruth_estimate0/data.csv");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const std::vector<TruthSample> truth = ReadEurocGroundTruth(path);
  ASSERT_EQ(truth.size(), 2895u);
  EXPECT_EQ(truth.front().t_ns, 1403715273262142976LL);
  EXPECT_EQ(truth.front().p_NB, Eigen::Vector3d(0.878895, 2.1834, 0.948427));
  EXPECT_NEAR(truth.front().q_BN.w(), 0.069433, 1e-5);
  EXPECT_NEAR(truth.front().q_BN.x(), 0.824237, 1e-5);  // conjugate of q_RS
  EXPECT_EQ(truth.front().beta_w, Eigen::Vector3d(-0.00224703, 0.0215352, 0.0770299));
  EXPECT_EQ(truth.front().beta_a, Eigen::Vector3d(-0.0180115, 0.0659796, 0.0309774));
  EXPECT_EQ(ReadPoseFile(path, TrajectoryFileFormat::kAuto).size(), truth.size());
}

}  // namespace
}  // namespace vigil
