// integrity.csv of a run folder and the integrity metrics in metrics.json.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vigil/io/io_test_util.h"
#include "vigil/io/run_io.h"

namespace vigil {
namespace {

using io_test::Contains;
using io_test::FreshDir;
using io_test::MessageOf;
using io_test::WriteFile;

RunRecord RecordWithIntegrity() {
  RunRecord r;
  r.label = "integrity";
  r.scenario = "straight_level";
  r.seed = 3;
  r.resolved_config_yaml = "run:\n  seed: 3\n";
  EstimateSample e;
  r.estimate = {e};
  IntegrityRecord a;
  a.t_ns = 1000;
  a.t1 = 1.5;
  a.t1_gate = 13.8;
  a.t1_threshold = 23.0;
  a.t2 = std::numeric_limits<double>::quiet_NaN();
  a.t2_threshold = 13.8;
  a.t3 = 0.25;
  a.t3_threshold = 11.6;
  a.fuse = true;
  a.reason = "pass";
  IntegrityRecord b = a;
  b.t_ns = 2000;
  b.t1 = 40.0;
  b.state = IntegrityState::kRejected;
  b.fuse = false;
  b.reset_to_gps = true;
  b.reason = "spoofing declared: T1, T2";  // the comma becomes ';' in the file
  b.event = IntegrityEvent::kSpoofing;
  b.jamming = true;
  r.integrity = {a, b};
  r.metrics.gps_attack_detected = 1;
  r.metrics.gps_detect_delay_s = 0.4;
  r.metrics.e2d_max_during_attack_m = 3.5;
  r.metrics.gps_false_alarms = 2;
  r.metrics.monitor_degraded_s = 12.5;
  r.metrics.gps_refused_s = 3.25;
  r.metrics.integrity_restores = 1;
  r.metrics.gps_readmissions = 4;
  return r;
}

TEST(RunIoIntegrity, IntegrityCsvAndMetricsRoundTrip) {
  const std::string dir = FreshDir("run_io_integrity");
  WriteRunFolder(RecordWithIntegrity(), dir);
  const RunRecord back = ReadRunFolder(dir);
  ASSERT_EQ(back.integrity.size(), 2u);
  EXPECT_EQ(back.integrity[0].t_ns, 1000);
  EXPECT_DOUBLE_EQ(back.integrity[0].t1, 1.5);
  EXPECT_TRUE(std::isnan(back.integrity[0].t2));
  EXPECT_DOUBLE_EQ(back.integrity[0].t3_threshold, 11.6);
  EXPECT_TRUE(back.integrity[0].fuse);
  EXPECT_EQ(back.integrity[1].state, IntegrityState::kRejected);
  EXPECT_FALSE(back.integrity[1].fuse);
  EXPECT_TRUE(back.integrity[1].reset_to_gps);
  EXPECT_EQ(back.integrity[1].reason, "spoofing declared: T1; T2");
  EXPECT_EQ(back.integrity[0].event, IntegrityEvent::kPass);
  EXPECT_EQ(back.integrity[1].event, IntegrityEvent::kSpoofing);
  EXPECT_FALSE(back.integrity[0].jamming);
  EXPECT_TRUE(back.integrity[1].jamming);
  EXPECT_DOUBLE_EQ(back.metrics.monitor_degraded_s, 12.5);
  EXPECT_DOUBLE_EQ(back.metrics.gps_refused_s, 3.25);
  EXPECT_EQ(back.metrics.integrity_restores, 1);
  EXPECT_EQ(back.metrics.gps_readmissions, 4);
  EXPECT_EQ(back.metrics.gps_attack_detected, 1);
  EXPECT_DOUBLE_EQ(back.metrics.gps_detect_delay_s, 0.4);
  EXPECT_DOUBLE_EQ(back.metrics.e2d_max_during_attack_m, 3.5);
  EXPECT_EQ(back.metrics.gps_false_alarms, 2);
}

TEST(RunIoIntegrity, NoAttackMetricsAreNull) {
  RunRecord r = RecordWithIntegrity();
  r.metrics = Metrics{};
  const nlohmann::json j = MetricsToJson(r.metrics);
  EXPECT_TRUE(j.at("gps_detect_delay_s").is_null());
  EXPECT_TRUE(j.at("e2d_max_during_attack_m").is_null());
  EXPECT_EQ(j.at("gps_attack_detected"), 0);
  EXPECT_EQ(j.at("gps_false_alarms"), 0);
}

TEST(RunIoIntegrity, BadStateInIntegrityCsvNamesTheLine) {
  const std::string dir = FreshDir("run_io_integrity_bad");
  WriteRunFolder(RecordWithIntegrity(), dir);
  WriteFile(dir + "/integrity.csv",
            "#t_ns,t1,t1_gate,t1_threshold,t2,t2_threshold,t3,t3_threshold,state,fuse,"
            "reset_to_gps,reason,event,jamming\n1000,1,2,3,nan,4,5,6,confused,1,0,pass,pass,0\n");
  const std::string msg = MessageOf([&] { ReadRunFolder(dir); });
  EXPECT_TRUE(Contains(msg, "integrity.csv")) << msg;
  EXPECT_TRUE(Contains(msg, "unknown state 'confused'")) << msg;
}

}  // namespace
}  // namespace vigil
