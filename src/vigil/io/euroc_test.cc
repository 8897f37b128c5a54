#include "vigil/io/euroc.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <utility>

#include "vigil/core/input_error_of.h"
#include "vigil/io/geodetic_gps_csv.h"
#include "vigil/io/io_test_util.h"
#include "vigil/io/io_util.h"
#include "vigil/sim/simulator.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;
using io_test::Contains;
using io_test::FreshDir;
using io_test::MessageOf;
using io_test::SharedData;
using io_test::WriteFile;

Dataset SmallDataset() {
  Dataset d;
  d.name = "synthetic \"small\"";
  d.g_N = Eigen::Vector3d(0.0, 0.0, 9.80665);
  for (int i = 0; i < 50; ++i) {
    ImuSample s;
    s.t_ns = 1'000'000'000LL + i * 5'000'000LL + (i % 3);
    s.w_B = Eigen::Vector3d(std::sin(0.1 * i), 1e-7 * i, -0.3);
    s.a_B = Eigen::Vector3d(0.1 * i, 1.0 / 3.0, -9.81 + std::cos(i));
    d.imu.push_back(s);
  }
  for (int i = 0; i < 4; ++i) {
    GpsFix f;
    f.t_ns = 1'000'000'000LL + i * 200'000'000LL;
    f.p_N = Eigen::Vector3d(25.0 * i + 0.123456789, -3.0, -150.0);
    f.R_p = Eigen::Vector3d(0.09, 0.09, 0.25).asDiagonal();
    if (i % 2 == 1) {
      f.v_N = Eigen::Vector3d(25.0, 0.1 * i, -0.01);
      f.R_v = Eigen::Vector3d(0.01, 0.02, 0.03).asDiagonal();
    }
    d.gps.push_back(f);
  }
  for (int i = 0; i < 10; ++i) {
    TruthSample s;
    s.t_ns = d.imu[static_cast<std::size_t>(i)].t_ns;
    s.p_NB = Eigen::Vector3d(0.25 * i, 0.0, -150.0);
    s.q_BN = Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitZ()));
    s.v_N = Eigen::Vector3d(25.0, 0.0, 0.0);
    s.beta_a = Eigen::Vector3d(0.5, -0.4, 0.4);
    s.beta_w = Eigen::Vector3d(0.04, -0.05, -0.05);
    d.truth.push_back(s);
  }
  d.imu_noise = ImuNoise{};
  d.imu_noise->accel_noise_density = 0.07071067811865475;
  return d;
}

void ExpectMatrixNear(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  EXPECT_LE((a - b).cwiseAbs().maxCoeff(), 1e-15 * b.cwiseAbs().maxCoeff()) << a << "\n" << b;
}

TEST(AslDataset, WriteThenReadRoundTrips) {
  const std::string dir = FreshDir("asl_roundtrip");
  const Dataset d = SmallDataset();
  WriteAslDataset(d, dir);
  const Dataset back = ReadAslDataset(dir);
  EXPECT_EQ(back.name, d.name);
  EXPECT_EQ(back.g_N, d.g_N);
  ASSERT_EQ(back.imu.size(), d.imu.size());
  for (std::size_t i = 0; i < d.imu.size(); ++i) {
    EXPECT_EQ(back.imu[i].t_ns, d.imu[i].t_ns);
    EXPECT_EQ(back.imu[i].w_B, d.imu[i].w_B);
    EXPECT_EQ(back.imu[i].a_B, d.imu[i].a_B);
  }
  ASSERT_EQ(back.gps.size(), d.gps.size());
  for (std::size_t i = 0; i < d.gps.size(); ++i) {
    EXPECT_EQ(back.gps[i].t_ns, d.gps[i].t_ns);
    EXPECT_EQ(back.gps[i].p_N, d.gps[i].p_N);
    ExpectMatrixNear(back.gps[i].R_p, d.gps[i].R_p);
    ASSERT_EQ(back.gps[i].v_N.has_value(), d.gps[i].v_N.has_value());
    if (d.gps[i].v_N) {
      EXPECT_EQ(*back.gps[i].v_N, *d.gps[i].v_N);
      ExpectMatrixNear(back.gps[i].R_v, d.gps[i].R_v);
    }
  }
  ASSERT_EQ(back.truth.size(), d.truth.size());
  for (std::size_t i = 0; i < d.truth.size(); ++i) {
    EXPECT_EQ(back.truth[i].t_ns, d.truth[i].t_ns);
    EXPECT_EQ(back.truth[i].p_NB, d.truth[i].p_NB);
    EXPECT_LE(back.truth[i].q_BN.angularDistance(d.truth[i].q_BN), 1e-15);
    EXPECT_EQ(back.truth[i].v_N, d.truth[i].v_N);
    EXPECT_EQ(back.truth[i].beta_a, d.truth[i].beta_a);
    EXPECT_EQ(back.truth[i].beta_w, d.truth[i].beta_w);
  }
  ASSERT_TRUE(back.imu_noise.has_value());
  EXPECT_EQ(back.imu_noise->accel_noise_density, d.imu_noise->accel_noise_density);
  EXPECT_EQ(back.imu_noise->gyro_noise_density, d.imu_noise->gyro_noise_density);
  EXPECT_EQ(back.imu_noise->accel_random_walk, d.imu_noise->accel_random_walk);
  EXPECT_EQ(back.imu_noise->gyro_random_walk, d.imu_noise->gyro_random_walk);
}

TEST(AslDataset, AcceptsTheMav0FolderItselfAndDropsStaleOptionalFiles) {
  const std::string dir = FreshDir("asl_mav0");
  WriteAslDataset(SmallDataset(), dir);
  Dataset bare = SmallDataset();
  bare.gps.clear();
  bare.truth.clear();
  bare.imu_noise.reset();
  WriteAslDataset(bare, dir);  // over the full one
  const Dataset back = ReadAslDataset(dir + "/mav0");
  EXPECT_EQ(back.imu.size(), bare.imu.size());
  EXPECT_TRUE(back.gps.empty());
  EXPECT_TRUE(back.truth.empty());
  EXPECT_FALSE(back.imu_noise.has_value());
}

TEST(AslDataset, WithoutVigilYamlUsesZUpGravityAndFolderName) {
  const std::string dir = FreshDir("asl_plain") + "/V1_01_easy";
  WriteAslDataset(SmallDataset(), dir);
  fs::remove(dir + "/mav0/vigil.yaml");
  const Dataset back = ReadAslDataset(dir + "/");
  EXPECT_EQ(back.name, "V1_01_easy");
  EXPECT_EQ(back.g_N, Eigen::Vector3d(0.0, 0.0, -9.81));
  EXPECT_EQ(ReadAslDataset(dir + "/mav0").name, "V1_01_easy");
}

TEST(AslDataset, NonDiagonalGpsCovarianceIsNotWritten) {
  Dataset d = SmallDataset();
  d.gps[1].R_p(0, 1) = d.gps[1].R_p(1, 0) = 0.01;
  const std::string dir = FreshDir("asl_nondiag");
  EXPECT_TRUE(Contains(MessageOf([&] { WriteAslDataset(d, dir); }), "non-diagonal covariance"));
}

/// A dataset folder whose imu0/data.csv is `imu_text`.
std::string FolderWithImu(const std::string& name, const std::string& imu_text) {
  std::string dir = FreshDir(name);
  WriteFile(dir + "/mav0/imu0/data.csv", imu_text);
  return dir;
}

const char* kImuHeader = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";

TEST(AslDataset, MissingFolderIsNamed) {
  const std::string dir = FreshDir("asl_missing") + "/nowhere";
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), dir + ": no such folder"));
}

TEST(AslDataset, MissingImuFileIsNamed) {
  const std::string dir = FreshDir("asl_no_imu");
  fs::create_directories(dir + "/mav0/cam0");
  EXPECT_TRUE(
      Contains(MessageOf([&] { ReadAslDataset(dir); }), dir + "/mav0/imu0/data.csv: missing"));
}

TEST(AslDataset, TruncatedImuRowNamesFileAndLine) {
  const std::string dir =
      FolderWithImu("asl_trunc", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n2,0,0,0,0,0\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }),
                       dir + "/mav0/imu0/data.csv:3: expected 7 columns, found 6"));
}

TEST(AslDataset, MalformedNumberNamesFileLineAndColumn) {
  const std::string dir = FolderWithImu(
      "asl_malformed", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n2,0,0,0,0,0,9,8\n");
  // "9,8" splits into an extra column: that is a column-count error on line 3.
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), "imu0/data.csv:3: expected 7"));
  const std::string dir2 = FolderWithImu(
      "asl_malformed2", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n2,0,0,1e,0,0,9.8\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir2); }),
                       dir2 + "/mav0/imu0/data.csv:3: column 4: '1e' is not a number"));
  const std::string dir3 =
      FolderWithImu("asl_malformed3", std::string(kImuHeader) + "1.5,0,0,0,0,0,9.8\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir3); }),
                       dir3 + "/mav0/imu0/data.csv:2: column 1: '1.5' is not an integer"));
}

TEST(AslDataset, NanAndInfiniteSamplesAreRejected) {
  const std::string nan =
      FolderWithImu("asl_nan", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n2,0,NaN,0,0,0,9.8\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(nan); }),
                       nan + "/mav0/imu0/data.csv:3: column 3: non-finite value 'NaN'"));
  const std::string inf =
      FolderWithImu("asl_inf", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n2,0,0,0,0,inf,9.8\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(inf); }),
                       inf + "/mav0/imu0/data.csv:3: column 6: non-finite value 'inf'"));
}

TEST(AslDataset, NonMonotonicAndDuplicateTimestampsAreRejected) {
  const std::string back = FolderWithImu(
      "asl_back", std::string(kImuHeader) + "5,0,0,0,0,0,9.8\n6,0,0,0,0,0,9.8\n4,0,0,0,0,0,9.8\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(back); }),
                       back + "/mav0/imu0/data.csv:4: timestamp 4 goes back"));
  // A repeated stamp with other values is an error; an exact repeat is dropped (next test).
  const std::string dup =
      FolderWithImu("asl_dup", std::string(kImuHeader) + "5,0,0,0,0,0,9.8\n5,0,0,0,0,0,9.7\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dup); }),
                       dup + "/mav0/imu0/data.csv:3: timestamp 5 duplicates"));
}

// A logger that records a stale sample again (same six values, same or later stamp): the
// sample is dropped, not fused twice, and reported.
TEST(AslDataset, RepeatedImuSamplesAreDroppedAndReported) {
  const std::string dir = FolderWithImu("asl_repeat", std::string(kImuHeader) +
                                                          "5,0,0,0.1,0,0,9.8\n5,0,0,0.1,0,0,9.8\n"
                                                          "7,0,0,0.1,0,0,9.8\n9,0,0,0.2,0,0,9.8\n");
  const Dataset d = ReadAslDataset(dir);
  ASSERT_EQ(d.imu.size(), 2u);
  EXPECT_EQ(d.imu[0].t_ns, 5);
  EXPECT_EQ(d.imu[1].t_ns, 9);
  EXPECT_EQ(d.imu_repeats_dropped, (std::vector<TimeNs>{5, 7}));
  ASSERT_FALSE(d.notes.empty());
  EXPECT_TRUE(Contains(d.notes.front(), "dropped 2 sample(s)")) << d.notes.front();
}

TEST(AslDataset, BadGpsRowsAreRejected) {
  const std::string dir = FolderWithImu("asl_gps", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  const std::string gps = dir + "/mav0/gps0/data.csv";
  WriteFile(gps, "#t,x,y,z,sx,sy,sz\n1,0,0,0,0.3,-0.3,0.5\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), gps + ":2: column 6: sigma"));
  WriteFile(gps, "1,0,0,0,0.3,0.3,0.5,25,0,0,0.1,,0.1\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }),
                       gps + ":1: velocity columns 8-13 must be all present or all empty"));
  WriteFile(gps, "1,0,0,0,0.3\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), gps + ":1: gps0/data.csv needs 7"));
}

const char* kBaroHeader = "#timestamp [ns],static pressure [kPa],pressure altitude [m]\n";
const char* kAirspeedHeader =
    "#timestamp [ns],indicated airspeed [m s^-1],dynamic pressure [kPa]\n";
const char* kMagHeader = "#timestamp [ns],h_x,h_y,h_z\n";

std::string AllNotes(const Dataset& d) {
  std::string notes;
  for (const std::string& n : d.notes) notes += n + "\n";
  return notes;
}

TEST(AslDataset, BaroSamplesAreReadWithTheStandardAtmosphereAltitude) {
  const std::string dir = FolderWithImu("asl_baro", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  WriteFile(dir + "/mav0/baro0/data.csv", std::string(kBaroHeader) +
                                              "20000000,101.325,0\n40000000,89.8746,1000\n"
                                              "60000001,98.5084457,237.198883\n");
  const Dataset d = ReadAslDataset(dir);
  ASSERT_EQ(d.baro.size(), 3u);
  EXPECT_EQ(d.baro[0].t_ns, 20000000);
  EXPECT_EQ(d.baro[1].t_ns, 40000000);
  EXPECT_EQ(d.baro[2].t_ns, 60000001);
  ASSERT_TRUE(d.baro[1].static_pressure_kpa.has_value());
  EXPECT_EQ(*d.baro[1].static_pressure_kpa, 89.8746);  // as read
  EXPECT_EQ(*d.baro[2].static_pressure_kpa, 98.5084457);
  // The altitude of the static pressure in the ICAO standard atmosphere (table: 89.8746 kPa at
  // 1000 m); the file's column agrees within 1 m + 1 %, so no note.
  EXPECT_EQ(d.baro[0].pressure_altitude_m, 0.0);
  EXPECT_NEAR(d.baro[1].pressure_altitude_m, 1000.0, 0.01);
  EXPECT_NEAR(d.baro[2].pressure_altitude_m, 237.14, 0.01);
  EXPECT_FALSE(Contains(AllNotes(d), "baro0")) << AllNotes(d);
  EXPECT_TRUE(d.airspeed.empty());
  EXPECT_TRUE(d.mag.empty());
}

// A logger that re-zeroes its altitude on the field: the altitude still comes from the static
// pressure (no step), and a note says where the column departs from it.
TEST(AslDataset, ReZeroedBaroAltitudeColumnIsNotedAndNotUsed) {
  const std::string dir =
      FolderWithImu("asl_baro_zeroed", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  const std::string csv = dir + "/mav0/baro0/data.csv";
  WriteFile(csv, std::string(kBaroHeader) + "1,101.325,0.5\n2,101.325,-50\n3,101.325,-60\n");
  const Dataset d = ReadAslDataset(dir);
  ASSERT_EQ(d.baro.size(), 3u);
  for (const BaroSample& b : d.baro) EXPECT_EQ(b.pressure_altitude_m, 0.0);
  const std::string notes = AllNotes(d);
  EXPECT_TRUE(Contains(notes, csv + ":3: pressure altitude column departs")) << notes;
  EXPECT_TRUE(Contains(notes, "by up to 60.0 m")) << notes;
}

TEST(AslDataset, BadBaroRowsNameFileAndLine) {
  const std::string dir =
      FolderWithImu("asl_baro_bad", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  const std::string csv = dir + "/mav0/baro0/data.csv";
  const std::string head = std::string(kBaroHeader) + "1,101.325,0\n";
  const std::pair<std::string, std::string> cases[] = {
      {"2,101.3x,0\n", csv + ":3: column 2: '101.3x' is not a number"},
      {"2,101.3\n", csv + ":3: expected 3 columns, found 2"},
      {"2,101.3,nan\n", csv + ":3: column 3: non-finite value 'nan'"},
      {"2,101325,0\n", csv + ":3: column 2: static pressure 101325 kPa is outside"},
      {"2,9.8,0\n", csv + ":3: column 2: static pressure 9.8 kPa is outside"},
      {"1,101.3,0\n", csv + ":3: timestamp 1 duplicates the previous row's (line 2)"},
      {"0,101.3,0\n", csv + ":3: timestamp 0 goes back"},
  };
  for (const auto& [row, expected] : cases) {
    WriteFile(csv, head + row);
    const std::string e = MessageOf([&] { ReadAslDataset(dir); });
    EXPECT_TRUE(Contains(e, expected)) << row << e;
  }
}

TEST(AslDataset, AirspeedSamplesAreReadAsIs) {
  const std::string dir =
      FolderWithImu("asl_airspeed", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  WriteFile(dir + "/mav0/airspeed0/data.csv",
            std::string(kAirspeedHeader) +
                "41000001,-5.95921612,-0.0217779018\n61000001,15.25,0.1424\n81000000,0,0\n");
  const Dataset d = ReadAslDataset(dir);
  ASSERT_EQ(d.airspeed.size(), 3u);
  EXPECT_EQ(d.airspeed[0].t_ns, 41000001);
  EXPECT_EQ(d.airspeed[0].indicated_mps, -5.95921612);  // negative at rest: kept as read
  EXPECT_EQ(d.airspeed[1].t_ns, 61000001);
  EXPECT_EQ(d.airspeed[1].indicated_mps, 15.25);
  EXPECT_EQ(d.airspeed[2].t_ns, 81000000);
  EXPECT_EQ(d.airspeed[2].indicated_mps, 0.0);
  EXPECT_TRUE(d.baro.empty());
  EXPECT_TRUE(d.mag.empty());
  EXPECT_FALSE(Contains(AllNotes(d), "airspeed0")) << AllNotes(d);
}

TEST(AslDataset, BadAirspeedRowsNameFileAndLine) {
  const std::string dir =
      FolderWithImu("asl_airspeed_bad", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  const std::string csv = dir + "/mav0/airspeed0/data.csv";
  const std::string head = std::string(kAirspeedHeader) + "1,15,0.14\n";
  const std::pair<std::string, std::string> cases[] = {
      {"2,abc,0.1\n", csv + ":3: column 2: 'abc' is not a number"},
      {"2,15,x\n", csv + ":3: column 3: 'x' is not a number"},  // the unused column too
      {"2,15\n", csv + ":3: expected 3 columns, found 2"},
      {"2,-inf,0.1\n", csv + ":3: column 2: non-finite value '-inf'"},
      {"2.5,15,0.1\n", csv + ":3: column 1: '2.5' is not an integer"},
      {"1,15,0.1\n", csv + ":3: timestamp 1 duplicates"},
  };
  for (const auto& [row, expected] : cases) {
    WriteFile(csv, head + row);
    const std::string e = MessageOf([&] { ReadAslDataset(dir); });
    EXPECT_TRUE(Contains(e, expected)) << row << e;
  }
}

TEST(AslDataset, MagnetometerSamplesAreReadInTheBodyFrame) {
  const std::string dir = FolderWithImu("asl_mag", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  WriteFile(dir + "/mav0/mag0/data.csv",
            std::string(kMagHeader) +
                "41000001,0.300000012,-0.00449999981,-0.84799999\n61000001,0.2975,-0.005,-0.8415\n"
                "81000000,0.2975,-0.005,-0.8415\n");
  const Dataset d = ReadAslDataset(dir);
  ASSERT_EQ(d.mag.size(), 3u);  // a repeated value is a slow sensor, not a stale sample: kept
  EXPECT_EQ(d.mag[0].t_ns, 41000001);
  EXPECT_EQ(d.mag[0].m_B, Eigen::Vector3d(0.300000012, -0.00449999981, -0.84799999));
  EXPECT_EQ(d.mag[1].t_ns, 61000001);
  EXPECT_EQ(d.mag[1].m_B, Eigen::Vector3d(0.2975, -0.005, -0.8415));
  EXPECT_EQ(d.mag[2].t_ns, 81000000);
  EXPECT_EQ(d.mag[2].m_B, d.mag[1].m_B);
  EXPECT_TRUE(d.baro.empty());
  EXPECT_TRUE(d.airspeed.empty());
  EXPECT_FALSE(Contains(AllNotes(d), "mag0")) << AllNotes(d);
}

TEST(AslDataset, BadMagnetometerRowsNameFileAndLine) {
  const std::string dir =
      FolderWithImu("asl_mag_bad", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  const std::string csv = dir + "/mav0/mag0/data.csv";
  const std::string head = std::string(kMagHeader) + "1,0.3,0,-0.8\n";
  const std::pair<std::string, std::string> cases[] = {
      {"2,0.3,0\n", csv + ":3: expected 4 columns, found 3"},
      {"2,0.3,,-0.8\n", csv + ":3: column 3: '' is not a number"},
      {"2,0.3,inf,-0.8\n", csv + ":3: column 3: non-finite value 'inf'"},
      {"0,0.3,0,-0.8\n", csv + ":3: timestamp 0 goes back"},
  };
  for (const auto& [row, expected] : cases) {
    WriteFile(csv, head + row);
    const std::string e = MessageOf([&] { ReadAslDataset(dir); });
    EXPECT_TRUE(Contains(e, expected)) << row << e;
  }
}

TEST(AslDataset, OtherSensorFoldersAreStillNotedAsUnused) {
  const std::string dir =
      FolderWithImu("asl_unused", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  WriteFile(dir + "/mav0/baro0/data.csv", std::string(kBaroHeader) + "1,101.325,0\n");
  WriteFile(dir + "/mav0/airspeed0/data.csv", std::string(kAirspeedHeader) + "1,0,0\n");
  WriteFile(dir + "/mav0/mag0/data.csv", std::string(kMagHeader) + "1,0.3,0,-0.8\n");
  fs::create_directories(dir + "/mav0/lidar0");
  const Dataset d = ReadAslDataset(dir);
  EXPECT_EQ(d.baro.size(), 1u);
  EXPECT_EQ(d.airspeed.size(), 1u);
  EXPECT_EQ(d.mag.size(), 1u);
  const std::string notes = AllNotes(d);
  EXPECT_TRUE(Contains(notes, dir + "/mav0/lidar0: not used")) << notes;
  for (const char* used : {"baro0: not used", "airspeed0: not used", "mag0: not used"}) {
    EXPECT_FALSE(Contains(notes, used)) << notes;
  }
}

TEST(AslDataset, BadSensorAndVigilYamlAreRejected) {
  const std::string dir = FolderWithImu("asl_yaml", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  const std::string sensor = dir + "/mav0/imu0/sensor.yaml";
  WriteFile(sensor,
            "%YAML:1.0\ngyroscope_noise_density: 1e-4\ngyroscope_random_walk: fast\n"
            "accelerometer_noise_density: 2e-3\naccelerometer_random_walk: 3e-3\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }),
                       sensor + ":3: gyroscope_random_walk: expected a finite number"));
  WriteFile(sensor, "%YAML:1.0\ngyroscope_noise_density: 1e-4\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }),
                       sensor + ": missing key 'gyroscope_random_walk'"));
  fs::remove(sensor);
  const std::string vigil = dir + "/mav0/vigil.yaml";
  WriteFile(vigil, "name: x\ngravity: [0, 0, 9.81]\n");
  EXPECT_TRUE(
      Contains(MessageOf([&] { ReadAslDataset(dir); }), vigil + ":2: unknown key 'gravity'"));
  WriteFile(vigil, "g_N: [0, 9.81]\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), vigil + ":1: g_N: expected"));
}

Dataset WithCamera(Dataset d) {
  CameraOptions camera;
  camera.distortion = "radtan";
  camera.k1 = -0.2;
  camera.k2 = 0.05;
  camera.p1 = 1e-4;
  d.camera = camera;
  d.pixel_sigma_px = 0.85;
  const Camera cam(camera);
  for (int f = 0; f < 3; ++f) {
    CameraFrame frame;
    frame.t_ns = d.imu[10 * static_cast<std::size_t>(f)].t_ns;
    if (f != 1) {  // the middle frame has no features
      for (std::uint64_t id = 0; id < 4; ++id) {
        FeatureObservation o;
        o.id = 100 * static_cast<std::uint64_t>(f) + id;
        o.xn = Eigen::Vector2d(0.1 * static_cast<double>(id) - 0.2, 1.0 / 3.0 - 0.05 * f);
        o.uv = cam.Project(Eigen::Vector3d(o.xn.x(), o.xn.y(), 1.0)).value();
        frame.features.push_back(o);
      }
    }
    d.frames.push_back(frame);
  }
  return d;
}

TEST(AslDataset, CameraCalibrationFeaturesAndPixelSigmaRoundTrip) {
  const std::string dir = FreshDir("camera_round_trip");
  const Dataset d = WithCamera(SmallDataset());
  WriteAslDataset(d, dir);
  EXPECT_TRUE(fs::exists(dir + "/mav0/cam0/sensor.yaml"));
  EXPECT_TRUE(fs::exists(dir + "/mav0/cam0/features.csv"));
  const Dataset r = ReadAslDataset(dir);
  ASSERT_TRUE(r.camera.has_value());
  EXPECT_EQ(r.camera->distortion, "radial-tangential");
  EXPECT_EQ(r.camera->k1, -0.2);
  EXPECT_EQ(r.camera->fx, d.camera->fx);
  EXPECT_EQ(r.pixel_sigma_px, 0.85);
  ASSERT_EQ(r.frames.size(), d.frames.size());
  for (std::size_t f = 0; f < d.frames.size(); ++f) {
    EXPECT_EQ(r.frames[f].t_ns, d.frames[f].t_ns);
    ASSERT_EQ(r.frames[f].features.size(), d.frames[f].features.size()) << f;
    for (std::size_t i = 0; i < d.frames[f].features.size(); ++i) {
      const FeatureObservation &a = r.frames[f].features[i], &b = d.frames[f].features[i];
      EXPECT_EQ(a.id, b.id);
      EXPECT_EQ(a.uv, b.uv);  // bit for bit: shortest round-trip numbers
      EXPECT_EQ(a.xn, b.xn);
    }
  }
  // Without frames and camera, a rewrite drops the stale camera files.
  WriteAslDataset(SmallDataset(), dir);
  EXPECT_FALSE(fs::exists(dir + "/mav0/cam0/sensor.yaml"));
  EXPECT_FALSE(fs::exists(dir + "/mav0/cam0/features.csv"));
  const Dataset plain = ReadAslDataset(dir);
  EXPECT_FALSE(plain.camera.has_value());
  EXPECT_TRUE(plain.frames.empty());
}

TEST(AslDataset, FourColumnFeaturesAreUndistortedThroughTheCalibration) {
  const std::string dir = FreshDir("camera_four_columns");
  const Dataset d = WithCamera(SmallDataset());
  WriteAslDataset(d, dir);
  const FeatureObservation& o = d.frames[0].features[1];
  WriteFile(dir + "/mav0/cam0/features.csv",
            "#timestamp [ns],id,u [px],v [px]\n" + std::to_string(d.frames[0].t_ns) + "," +
                std::to_string(o.id) + "," + io_detail::Num(o.uv.x()) + "," +
                io_detail::Num(o.uv.y()) + "\n");
  const Dataset r = ReadAslDataset(dir);
  ASSERT_EQ(r.frames.size(), 1u);
  ASSERT_EQ(r.frames[0].features.size(), 1u);
  EXPECT_LT((r.frames[0].features[0].xn - o.xn).norm(), 1e-12);
}

TEST(AslDataset, BadFeatureFilesNameFileAndLine) {
  const std::string dir = FreshDir("camera_bad_features");
  const Dataset d = WithCamera(SmallDataset());
  WriteAslDataset(d, dir);
  const std::string csv = dir + "/mav0/cam0/features.csv";
  const std::string head = "#timestamp [ns],id,u [px],v [px],x_n,y_n\n";
  WriteFile(csv, head + "10,1,100,100,0,0\n10,1,101,100,0,0\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), csv + ":3"));
  WriteFile(csv, head + "20,1,100,100,0,0\n10,2,100,100,0,0\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), csv + ":3"));
  WriteFile(csv, head + "20,1,100,,0,0\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), csv + ":2"));
  WriteFile(csv, head + "20,-1,100,100,0,0\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), csv + ":2"));
  WriteFile(csv, "#t,id,u\n20,1,100\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), "needs 4 columns"));
  fs::remove(dir + "/mav0/cam0/sensor.yaml");
  WriteFile(csv, head + "20,1,100,100,0,0\n");
  EXPECT_TRUE(Contains(MessageOf([&] { ReadAslDataset(dir); }), "without a calibration"));
}

TEST(RealData, ReadsEurocV101MicroFolder) {
  const std::string dir = SharedData("euroc_v101_micro");
  if (!fs::exists(dir + "/mav0/imu0/data.csv")) GTEST_SKIP() << "shared data absent: " << dir;
  const Dataset d = ReadAslDataset(dir);
  EXPECT_EQ(d.name, "euroc_v101_micro");
  EXPECT_GT(d.imu.size(), 20000u);
  EXPECT_EQ(d.imu.front().t_ns, 1403715273262142976LL);
  EXPECT_EQ(d.imu.front().a_B.x(), 9.0874956666666655);
  EXPECT_FALSE(d.truth.empty());
  EXPECT_TRUE(d.gps.empty());
  EXPECT_EQ(d.g_N, Eigen::Vector3d(0.0, 0.0, -9.81));
  ASSERT_TRUE(d.imu_noise.has_value());  // values of mav0/imu0/sensor.yaml
  EXPECT_EQ(d.imu_noise->gyro_noise_density, 1.6968e-04);
  EXPECT_EQ(d.imu_noise->gyro_random_walk, 1.9393e-05);
  EXPECT_EQ(d.imu_noise->accel_noise_density, 2.0e-3);
  EXPECT_EQ(d.imu_noise->accel_random_walk, 3.0e-3);
  // The camera folder has images but no features: the calibration is read, frames stay empty
  // for the image pipeline.
  ASSERT_TRUE(d.camera.has_value());
  EXPECT_EQ(d.camera->width, 752);
  EXPECT_EQ(d.camera->height, 480);
  EXPECT_EQ(d.camera->fx, 458.654);
  EXPECT_EQ(d.camera->distortion, "radial-tangential");
  EXPECT_TRUE(d.frames.empty());
}

// A simulated NED flight is written with geodetic GPS around sim.origin and read back into the
// same N (vigil.yaml keeps the origin): positions to round-off, covariances to the rotation the
// file's per-fix NED accuracy implies, attack labels kept.
TEST(AslDataset, SimulatedGpsIsWrittenGeodeticallyAndReadBackIntoN) {
  SimOptions sim;
  sim.trajectory.duration_s = 20.0;
  sim.gps.available_until_s = -1.0;
  sim.gps.report_velocity = true;
  sim.gps.attack.type = GpsAttackType::kJump;
  sim.gps.attack.start_s = 10.0;
  Dataset d = Simulate(sim, 101);
  ASSERT_TRUE(d.geo_origin.has_value());
  ASSERT_FALSE(d.gps_attacked.empty());
  const std::string dir = FreshDir("asl_geodetic");
  WriteAslDataset(d, dir);
  const std::string gps_csv = dir + "/mav0/gps0/data.csv";
  ASSERT_TRUE(IsGeodeticGpsCsv(gps_csv));
  const GeodeticGpsLog log = ReadGeodeticGpsCsv(gps_csv);
  EXPECT_NEAR(log.fixes.front().position.lat_deg, sim.origin.lat_deg, 1e-4);  // starts near it
  const Dataset back = ReadAslDataset(dir);
  ASSERT_TRUE(back.geo_origin.has_value());
  EXPECT_EQ(back.geo_origin->lat_deg, sim.origin.lat_deg);
  EXPECT_EQ(back.geo_origin->lon_deg, sim.origin.lon_deg);
  EXPECT_EQ(back.geo_origin->h_m, sim.origin.h_m);
  EXPECT_EQ(back.g_N, d.g_N);  // stated in vigil.yaml
  // What the simulator states of its air-data sensors, kept in their sensor.yaml files.
  ASSERT_TRUE(d.mag_declination_deg && d.mag_sigma_relative && d.baro_sigma_m &&
              d.airspeed_sigma_mps && d.zero_sideslip);
  EXPECT_TRUE(*d.zero_sideslip);  // a parametric flight crabbed into the wind
  EXPECT_EQ(back.zero_sideslip, d.zero_sideslip);
  EXPECT_EQ(back.mag_declination_deg, d.mag_declination_deg);
  EXPECT_EQ(back.mag_sigma_relative, d.mag_sigma_relative);
  EXPECT_EQ(back.baro_sigma_m, d.baro_sigma_m);
  EXPECT_EQ(back.airspeed_sigma_mps, d.airspeed_sigma_mps);
  ASSERT_EQ(back.gps.size(), d.gps.size());
  EXPECT_EQ(back.gps_attacked, d.gps_attacked);
  for (std::size_t i = 0; i < d.gps.size(); ++i) {
    EXPECT_EQ(back.gps[i].t_ns, d.gps[i].t_ns);
    EXPECT_LT((back.gps[i].p_N - d.gps[i].p_N).norm(), 1e-6) << i;
    // The file states the accuracy in the NED axes at the fix, turned from N's by the angle
    // |p|/R subtended at the Earth's centre; the simulator's diagonal R_p is in N's axes.
    const double angle = d.gps[i].p_N.norm() / 6.36e6;
    EXPECT_LT((back.gps[i].R_p - d.gps[i].R_p).norm(), 2.0 * angle * d.gps[i].R_p.norm() + 1e-12)
        << i;
    ASSERT_TRUE(back.gps[i].v_N.has_value());
    EXPECT_LT((*back.gps[i].v_N - *d.gps[i].v_N).norm(), 1e-9) << i;
  }
  EXPECT_TRUE(back.notes.empty()) << back.notes.front();
}

// What a log states of its vehicle's sideslip is true or false, and anything else is named.
TEST(AslDataset, ZeroSideslipInTheAirspeedYamlIsReadOrNamed) {
  const std::string dir =
      FolderWithImu("asl_sideslip", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  fs::create_directories(dir + "/mav0/airspeed0");
  WriteFile(dir + "/mav0/airspeed0/data.csv",
            "#timestamp [ns],indicated airspeed [m s^-1],dynamic pressure [kPa]\n1,20,0.245\n");
  EXPECT_FALSE(ReadAslDataset(dir).zero_sideslip.has_value());  // a log that says nothing
  WriteFile(dir + "/mav0/airspeed0/sensor.yaml", "sensor_type: airspeed\nzero_sideslip: false\n");
  EXPECT_EQ(ReadAslDataset(dir).zero_sideslip, std::optional<bool>(false));
  WriteFile(dir + "/mav0/airspeed0/sensor.yaml", "sensor_type: airspeed\nzero_sideslip: maybe\n");
  const std::string e = MessageOf([&] { ReadAslDataset(dir); });
  EXPECT_TRUE(Contains(e, "airspeed0/sensor.yaml:2: zero_sideslip: expected true or false")) << e;
}

TEST(AslDataset, BadGeodeticOriginInVigilYamlIsNamed) {
  const std::string dir =
      FolderWithImu("asl_bad_origin", std::string(kImuHeader) + "1,0,0,0,0,0,9.8\n");
  WriteFile(dir + "/mav0/vigil.yaml", "name: x\norigin: [45, 200, 0]\n");
  const std::string e = MessageOf([&] { ReadAslDataset(dir); });
  EXPECT_TRUE(Contains(e, "vigil.yaml:2: origin: longitude 200")) << e;
}

// The real fixed-wing log (../shared/data, not in the repository).
TEST(AslDataset, ReadsTheUmnThorFlightLog) {
  const std::string dir = SharedData("flight_logs/umn_thor_flight75");
  if (!fs::exists(dir + "/mav0/imu0/data.csv")) GTEST_SKIP() << dir << " is absent";
  const Dataset d = ReadAslDataset(dir);
  EXPECT_EQ(d.name, "umn_thor_flight75");
  EXPECT_EQ(d.imu.size(), 34810u);  // 34 811 rows, one repeating its predecessor exactly
  ASSERT_EQ(d.imu_repeats_dropped.size(), 1u);
  EXPECT_EQ(d.imu_repeats_dropped[0], 693241027832);
  ASSERT_EQ(d.gps.size(), 674u);
  ASSERT_TRUE(d.geo_origin.has_value());
  EXPECT_DOUBLE_EQ(d.geo_origin->lat_deg, 45.3288346);  // the first fix
  EXPECT_DOUBLE_EQ(d.geo_origin->lon_deg, -93.2309515);
  EXPECT_LT(d.gps.front().p_N.norm(), 1e-9);
  EXPECT_NEAR(d.gps.front().R_p(0, 0), 4.0, 1e-12);  // dataset.gps.sigma_h_m default
  ASSERT_TRUE(d.gps.front().v_N.has_value());
  EXPECT_TRUE(d.truth.empty());
  EXPECT_NEAR(d.g_N.z(), 9.806, 0.002);  // WGS-84 normal gravity at 45.3° N, 250 m
  EXPECT_EQ(d.g_N.x(), 0.0);
  ASSERT_TRUE(d.imu_noise.has_value());
  EXPECT_EQ(d.imu_noise->accel_noise_density, MemsImuNoise().accel_noise_density);
  // The aircraft's own EKF, in the same N: it starts on the field, metres from the first fix.
  ASSERT_EQ(d.onboard.size(), 33573u);
  EXPECT_LT(d.onboard.front().p_NB.head<2>().norm(), 10.0);
  // Heading east at rest (yaw 90°): body x points along N's y axis.
  const Eigen::Vector3d x_B_in_N = d.onboard.front().q_BN.conjugate() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(x_B_in_N.y(), std::cos(0.1396), 0.01);
  // The horizontal extent of the flight is a few hundred metres around the field.
  double max_h = 0.0;
  for (const GpsFix& f : d.gps) max_h = std::max(max_h, f.p_N.head<2>().norm());
  EXPECT_GT(max_h, 200.0);
  EXPECT_LT(max_h, 3000.0);
  std::string notes;
  for (const std::string& n : d.notes) notes += n + "\n";
  // baro0, airspeed0 and mag0 are read (next test); the log re-zeroes its pressure altitude
  // column on the field 4 s after the start (data row 201, line 202).
  for (const char* note : {"sensor.yaml: missing", "no accuracy columns", "dropped 1 sample",
                           "baro0/data.csv:202: pressure altitude column departs"}) {
    EXPECT_TRUE(Contains(notes, note)) << note << " not in\n" << notes;
  }
  EXPECT_FALSE(Contains(notes, "not used")) << notes;
}

// The log's air data and magnetometer: 50 Hz over the whole log, in the IMU's time base.
TEST(AslDataset, ReadsTheUmnThorAirDataAndMagnetometer) {
  const std::string dir = SharedData("flight_logs/umn_thor_flight75");
  for (const char* csv : {"imu0", "baro0", "airspeed0", "mag0"}) {
    const std::string path = dir + "/mav0/" + csv + "/data.csv";
    if (!fs::exists(path)) GTEST_SKIP() << path << " is absent";
  }
  const Dataset d = ReadAslDataset(dir);
  ASSERT_FALSE(d.imu.empty());
  const double span_s = ToSeconds(d.imu.back().t_ns - d.imu.front().t_ns);
  EXPECT_GT(span_s, 600.0);
  const auto rate_hz = [](std::size_t n, TimeNs first, TimeNs last) {
    return static_cast<double>(n - 1) / ToSeconds(last - first);
  };
  ASSERT_EQ(d.baro.size(), 34811u);  // every row: repeated values are kept
  ASSERT_EQ(d.airspeed.size(), 34811u);
  ASSERT_EQ(d.mag.size(), 34811u);
  EXPECT_NEAR(rate_hz(d.baro.size(), d.baro.front().t_ns, d.baro.back().t_ns), 50.0, 0.5);
  EXPECT_NEAR(rate_hz(d.airspeed.size(), d.airspeed.front().t_ns, d.airspeed.back().t_ns), 50.0,
              0.5);
  EXPECT_NEAR(rate_hz(d.mag.size(), d.mag.front().t_ns, d.mag.back().t_ns), 50.0, 0.5);
  // Same time base as the IMU: they start and end with it.
  for (const TimeNs t : {d.baro.front().t_ns, d.airspeed.front().t_ns, d.mag.front().t_ns}) {
    EXPECT_EQ(t, d.imu.front().t_ns);
  }
  for (const TimeNs t : {d.baro.back().t_ns, d.airspeed.back().t_ns, d.mag.back().t_ns}) {
    EXPECT_EQ(t, d.imu.back().t_ns);
  }

  ASSERT_TRUE(d.baro.front().static_pressure_kpa.has_value());
  EXPECT_EQ(*d.baro.front().static_pressure_kpa, 98.5084457);
  double h_min = 1e9, h_max = -1e9;
  for (const BaroSample& b : d.baro) {
    h_min = std::min(h_min, b.pressure_altitude_m);
    h_max = std::max(h_max, b.pressure_altitude_m);
  }
  // A field ~240 m above sea level, a flight some 70 m above it (the GPS altitude: 244-319 m).
  EXPECT_GT(h_min, 100.0);
  EXPECT_LT(h_max, 700.0);
  EXPECT_GT(h_max - h_min, 40.0);

  double v_min = 1e9, v_max = -1e9;
  for (const AirspeedSample& a : d.airspeed) {
    v_min = std::min(v_min, a.indicated_mps);
    v_max = std::max(v_max, a.indicated_mps);
  }
  EXPECT_GT(v_max, 10.0);
  EXPECT_LT(v_max, 30.0);
  EXPECT_LT(v_min, 0.0);  // the pitot's offset at rest, kept as read
  EXPECT_EQ(d.airspeed.front().indicated_mps, -5.95921612);

  double n_min = 1e9, n_max = 0.0;
  for (const MagSample& m : d.mag) {
    n_min = std::min(n_min, m.m_B.norm());
    n_max = std::max(n_max, m.m_B.norm());
  }
  EXPECT_GT(n_min, 0.3);
  EXPECT_LT(n_max, 2.0);
  EXPECT_EQ(d.mag.front().m_B, Eigen::Vector3d(0.300000012, -0.00449999981, -0.84799999));
  // The same samples in the body's axes when the sensor's are stated (dataset.mag_axes).
  DatasetOptions o;
  o.mag_axes = "x,-y,-z";
  const Dataset flipped = ReadAslDataset(dir, o);
  EXPECT_EQ(flipped.mag.front().m_B, Eigen::Vector3d(0.300000012, 0.00449999981, 0.84799999));
}

TEST(DatasetOptions, MagAxesAreThreeDistinctSignedAxes) {
  EXPECT_TRUE(SignedAxes("x,y,z", "k").isIdentity());
  const Eigen::Matrix3d R = SignedAxes("-y,x,+z", "k");
  EXPECT_EQ(R * Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(-2, 1, 3));
  for (const char* bad : {"", "x,y", "x,y,z,x", "x,x,z", "x,y,w", "x,,z", "xy,z", "x;y;z"}) {
    EXPECT_THROW(SignedAxes(bad, "dataset.mag_axes"), InputError) << bad;
    EXPECT_NE(InputErrorOf([&] { SignedAxes(bad, "dataset.mag_axes"); }).find("dataset.mag_axes"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace vigil
