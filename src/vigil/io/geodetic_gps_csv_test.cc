#include "vigil/io/geodetic_gps_csv.h"

#include <gtest/gtest.h>

#include "vigil/io/io_test_util.h"

namespace vigil {
namespace {

using io_test::Contains;
using io_test::FreshDir;
using io_test::MessageOf;
using io_test::WriteFile;

const char* kAslHeader =
    "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],v_N [m s^-1],v_E [m s^-1],"
    "v_D [m s^-1]\n";

TEST(GeodeticGpsCsv, ReadsTheAslLogFormatWithDefaultAccuracy) {
  const std::string path = WriteFile(FreshDir("geo_asl") + "/data.csv",
                                     std::string(kAslHeader) +
                                         "22041000366,45.3288346,-93.2309515,250.439362,"
                                         "-0.245514378,0.254152358,-0.334165305\n"
                                         "23020999908,45.3288345,-93.2309523,250.103317,,,\n");
  ASSERT_TRUE(IsGeodeticGpsCsv(path));
  GpsAccuracyDefaults defaults;
  defaults.sigma_h_m = 3.0;
  defaults.sigma_v_m = 6.0;
  defaults.sigma_vel_mps = 0.5;
  const GeodeticGpsLog log = ReadGeodeticGpsCsv(path, defaults);
  ASSERT_EQ(log.fixes.size(), 2u);
  EXPECT_FALSE(log.has_accuracy);
  EXPECT_TRUE(log.attacked.empty());
  const GeodeticFix& f = log.fixes[0];
  EXPECT_EQ(f.t_ns, 22041000366);
  EXPECT_DOUBLE_EQ(f.position.lat_deg, 45.3288346);
  EXPECT_DOUBLE_EQ(f.position.lon_deg, -93.2309515);
  EXPECT_DOUBLE_EQ(f.position.h_m, 250.439362);
  ASSERT_TRUE(f.v_NED.has_value());
  EXPECT_DOUBLE_EQ(f.v_NED->z(), -0.334165305);
  EXPECT_DOUBLE_EQ(f.R_p_NED(0, 0), 9.0);
  EXPECT_DOUBLE_EQ(f.R_p_NED(1, 1), 9.0);
  EXPECT_DOUBLE_EQ(f.R_p_NED(2, 2), 36.0);
  EXPECT_DOUBLE_EQ(f.R_v_NED(2, 2), 0.25);
  EXPECT_FALSE(log.fixes[1].v_NED.has_value());
}

TEST(GeodeticGpsCsv, WriteReadRoundTripWithAccuracyAndLabels) {
  std::vector<GeodeticFix> fixes;
  fixes.push_back(MakeGeodeticFix(1000, {47.397742, 8.545594, 488.123456789}, 0.3, 0.5,
                                  Eigen::Vector3d(24.9, -0.1, 0.3), 0.1));
  fixes.push_back(MakeGeodeticFix(2000, {47.3977421, 8.5455941, 488.2}, 0.35, 0.55));
  const std::vector<bool> attacked = {false, true};
  const std::string path = FreshDir("geo_rt") + "/data.csv";
  WriteGeodeticGpsCsv(path, fixes, attacked);
  const GeodeticGpsLog log = ReadGeodeticGpsCsv(path);
  ASSERT_EQ(log.fixes.size(), 2u);
  EXPECT_TRUE(log.has_accuracy);
  EXPECT_EQ(log.attacked, attacked);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(log.fixes[i].t_ns, fixes[i].t_ns);
    EXPECT_EQ(log.fixes[i].position.lat_deg, fixes[i].position.lat_deg);  // exact
    EXPECT_EQ(log.fixes[i].position.lon_deg, fixes[i].position.lon_deg);
    EXPECT_EQ(log.fixes[i].position.h_m, fixes[i].position.h_m);
    EXPECT_LT((log.fixes[i].R_p_NED - fixes[i].R_p_NED).norm(), 1e-15);
    EXPECT_EQ(log.fixes[i].v_NED.has_value(), fixes[i].v_NED.has_value());
  }
  EXPECT_EQ(*log.fixes[0].v_NED, *fixes[0].v_NED);
  EXPECT_NEAR(log.fixes[0].R_v_NED(1, 1), 0.01, 1e-15);
}

TEST(GeodeticGpsCsv, StrictErrorsNameFileLineAndField) {
  const std::string dir = FreshDir("geo_bad");
  const std::string h =
      "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],"
      "sigma_h [m],sigma_v [m]\n";
  const std::string ok = "1000,45.0,7.0,100.0,2.0,4.0\n";
  auto error = [&](const std::string& name, const std::string& text) {
    const std::string path = WriteFile(dir + "/" + name + ".csv", text);
    return MessageOf([&] { ReadGeodeticGpsCsv(path); });
  };
  std::string e = error("lat", h + ok + "2000,91.0,7.0,100.0,2.0,4.0\n");
  EXPECT_TRUE(Contains(e, "lat.csv:3: latitude 91")) << e;
  e = error("lon", h + ok + "2000,45.0,-181.5,100.0,2.0,4.0\n");
  EXPECT_TRUE(Contains(e, "lon.csv:3: longitude -181.5")) << e;
  e = error("height", h + ok + "2000,45.0,7.0,1e6,2.0,4.0\n");
  EXPECT_TRUE(Contains(e, "height.csv:3: height")) << e;
  e = error("nan_sigma", h + "1000,45.0,7.0,100.0,nan,4.0\n");
  EXPECT_TRUE(Contains(e, "nan_sigma.csv:2: column 5")) << e;  // NaN is refused as a number
  e = error("neg_sigma", h + "1000,45.0,7.0,100.0,-2.0,4.0\n");
  EXPECT_TRUE(Contains(e, "neg_sigma.csv:2: position covariance")) << e;
  e = error("zero_sigma", h + "1000,45.0,7.0,100.0,2.0,0\n");
  EXPECT_TRUE(Contains(e, "zero_sigma.csv:2: position covariance")) << e;
  e = error("empty_sigma", h + "1000,45.0,7.0,100.0,,4.0\n");
  EXPECT_TRUE(Contains(e, "empty_sigma.csv:2: sigma_h (column 5) is empty")) << e;
  e = error("time", h + ok + ok);
  EXPECT_TRUE(Contains(e, "time.csv:3: timestamp 1000 duplicates")) << e;
  e = error("short", h + ok + "2000,45.0,7.0,100.0,2.0\n");
  EXPECT_TRUE(Contains(e, "short.csv:3: expected 6 columns")) << e;
  e = error("word", h + "1000,45.0,seven,100.0,2.0,4.0\n");
  EXPECT_TRUE(Contains(e, "word.csv:2: column 3")) << e;
  e = error("unknown",
            "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],hdop\n"
            "1000,45.0,7.0,100.0,1.2\n");
  EXPECT_TRUE(Contains(e, "unknown.csv: header column 5 'hdop'")) << e;
  e = error("noheader", ok);
  EXPECT_TRUE(Contains(e, "noheader.csv: missing header")) << e;
  e = error("order",
            "#latitude [deg],timestamp [ns],longitude [deg],altitude [m]\n"
            "45.0,1000,7.0,100.0\n");
  EXPECT_TRUE(Contains(e, "columns 1-4")) << e;
  e = error("onlyh",
            "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],sigma_h [m]\n"
            "1000,45.0,7.0,100.0,2.0\n");
  EXPECT_TRUE(Contains(e, "both columns sigma_h and sigma_v")) << e;
  e = error("partial_v", std::string(kAslHeader) + "1000,45.0,7.0,100.0,1.0,,2.0\n");
  EXPECT_TRUE(Contains(e, "partial_v.csv:2: v_N, v_E, v_D")) << e;
  e = error("speed", std::string(kAslHeader) + "1000,45.0,7.0,100.0,3000,0,0\n");
  EXPECT_TRUE(Contains(e, "speed.csv:2: speed 3000")) << e;
  e = error("label",
            "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],attacked\n"
            "1000,45.0,7.0,100.0,2\n");
  EXPECT_TRUE(Contains(e, "label.csv:2: attacked (column 5) must be 0 or 1")) << e;
  e = error("dup",
            "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],attacked,attacked\n"
            "1000,45.0,7.0,100.0,0,0\n");
  EXPECT_TRUE(Contains(e, "appears twice")) << e;
  GpsAccuracyDefaults bad;
  bad.sigma_v_m = -1.0;
  const std::string path = WriteFile(dir + "/fine.csv", h + ok);
  e = MessageOf([&] { ReadGeodeticGpsCsv(path, bad); });
  EXPECT_TRUE(Contains(e, "dataset.gps.sigma_v_m")) << e;
}

TEST(GeodeticGpsCsv, WriterRefusesWhatTheFileCannotHold) {
  std::vector<GeodeticFix> fixes = {MakeGeodeticFix(1, {45.0, 7.0, 100.0}, 1.0, 2.0)};
  fixes[0].R_p_NED(0, 0) = 4.0;  // σ_N ≠ σ_E
  const std::string dir = FreshDir("geo_wbad");
  EXPECT_TRUE(Contains(MessageOf([&] { WriteGeodeticGpsCsv(dir + "/a.csv", fixes); }),
                       "not diag(sigma_h²"));
  fixes[0] = MakeGeodeticFix(1, {95.0, 7.0, 100.0}, 1.0, 2.0);
  EXPECT_TRUE(Contains(MessageOf([&] { WriteGeodeticGpsCsv(dir + "/b.csv", fixes); }), "latitude"));
  fixes[0] = MakeGeodeticFix(1, {45.0, 7.0, 100.0}, 1.0, 2.0);
  EXPECT_TRUE(Contains(MessageOf([&] {
                         WriteGeodeticGpsCsv(dir + "/c.csv", fixes, {true, false});
                       }),
                       "2 attack labels for 1 fixes"));
}

}  // namespace
}  // namespace vigil
