// The RMS over GPS outages: samples between fixes closer than the gap are not in an outage, those
// in a longer gap (or after the last fix, at the end) are, whether the samples lag the fixes or
// not.
#include "vigil/eval/outage_rms.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vigil {
namespace {

TEST(OutageRms, SplitsTheSamplesAtTheGaps) {
  for (const bool lagging : {false, true}) {
    OutageRms r(2.0, 0);
    // Fixes every 0.2 s up to 10 s, none from 10 s to 70 s, then again to 80 s; samples at 10 Hz
    // with error 1 m with GPS and 10 m without.
    std::vector<TimeNs> fixes;
    for (double t = 0.0; t <= 80.0 + 1e-9; t += 0.2) {
      if (t <= 10.0 + 1e-9 || t >= 70.0 - 1e-9) fixes.push_back(FromSeconds(t));
    }
    std::size_t next_fix = 0;
    if (lagging) {
      for (TimeNs f : fixes) r.AddFix(f);  // a back end writing long after the fixes
      next_fix = fixes.size();
    }
    for (int i = 1; i <= 850; ++i) {
      const TimeNs t = FromSeconds(0.1 * i - 0.05);  // between fixes, never at one
      while (next_fix < fixes.size() && fixes[next_fix] <= t) r.AddFix(fixes[next_fix++]);
      const bool out = t > FromSeconds(10.0) && t < FromSeconds(70.0);
      const bool after = t > FromSeconds(80.0);  // no fix from 80 s to the end at 85 s: a gap
      r.AddSample(t, out || after ? 100.0 : 1.0);
    }
    r.Finish(FromSeconds(85.0));
    EXPECT_EQ(r.samples(), 850);
    EXPECT_EQ(r.outage_samples(), 600 + 50);
    EXPECT_NEAR(r.outage_rms(), 10.0, 1e-9) << (lagging ? "lagging" : "in step");
    EXPECT_NEAR(r.rms(), std::sqrt((650 * 100.0 + 200 * 1.0) / 850.0), 1e-9);
  }
}

TEST(OutageRms, NoOutageIsNaN) {
  OutageRms r(2.0, 0);
  for (int i = 0; i <= 100; ++i) {
    r.AddFix(FromSeconds(0.2 * i));
    r.AddSample(FromSeconds(0.2 * i + 0.1), 4.0);
  }
  r.Finish(FromSeconds(20.1));
  EXPECT_TRUE(std::isnan(r.outage_rms()));
  EXPECT_NEAR(r.rms(), 2.0, 1e-12);
}

}  // namespace
}  // namespace vigil
