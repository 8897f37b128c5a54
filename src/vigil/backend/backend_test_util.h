// The synthetic flight of the back end's tests (backend_test.cc, runtime/async_smoother_test.cc):
// a keyframe chain that drifts through a GPS outage and is pulled back by the fixes that return,
// fed to a back end as the navigator would feed it.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <vector>

#include "vigil/core/random.h"
#include "vigil/core/so3.h"
#include "vigil/pipeline/smoother.h"

namespace vigil::test {

constexpr double kKeyframeS = 4.0;  // 100 m at 25 m/s
constexpr double kOutageStartS = 30.0, kOutageEndS = 630.0, kEndS = 700.0;

inline KeyframePose TruthAt(double t_s) {
  return {FromSeconds(t_s), Eigen::Vector3d(25.0 * t_s, 0.0, -150.0),
          Eigen::Quaterniond::Identity()};
}

/// The visual-inertial drift accumulated by t: none before the outage, growing through it (a
/// heading error plus a random walk), constant after it (GPS aids the filter again).
class Drift {
 public:
  explicit Drift(std::uint64_t seed) {
    Rng rng(seed);
    for (double t = 0.0; t <= kEndS; t += 1.0) {
      walk_ += 0.3 * rng.NormalVector<3>();
      walk_.z() *= 0.3;
      walks_.push_back(walk_);
    }
  }
  Eigen::Vector3d At(double t_s) const {
    if (t_s < kOutageStartS) return Eigen::Vector3d::Zero();
    const double u = std::min(t_s, kOutageEndS) - kOutageStartS;
    const Eigen::Vector3d heading(0.0, 0.15 * u, 0.0);  // 0.6 % of the distance flown
    const std::size_t i = static_cast<std::size_t>(u);  // the walk interpolated: continuous
    const double w = u - static_cast<double>(i);
    const Eigen::Vector3d walk =
        (1.0 - w) * walks_[i] + w * walks_[std::min(i + 1, walks_.size() - 1)];
    return heading + walk - walks_[0];
  }

 private:
  Eigen::Vector3d walk_ = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> walks_;
};

struct Flown {
  double filter_rms_outage = 0.0, written_rms_outage = 0.0;
  double max_live_step_m = 0.0;
  std::uint32_t resets = 0;
  double correction_left_end_m = 0.0;
  std::size_t estimates = 0;
  int window_max = 0;
  std::size_t written_before_end = 0;
  bool in_order = true;
  std::size_t imu_held_max = 0;
  std::vector<PoseSample> written_all;
  std::int64_t solves = 0;
};

/// Feeds the back end as the navigator would: keyframes every 4 s, each linked when it is two
/// keyframes old; fixes at 5 Hz outside the outage tied to the newest keyframe; estimates at
/// 10 Hz; IMU samples (level, at rest: only their number matters here) and live outputs at
/// 100 Hz.
inline Flown Fly(TrajectorySmoother& be, std::uint64_t seed) {
  const Drift drift(seed);
  Rng rng(seed + 1000);
  // The filter's estimate at time t of the pose at time s: drifted by the drift up to s; from the
  // first returning fix on, everything it holds shifted back by the drift of the outage.
  auto filter_at = [&](double s, double t) {
    KeyframePose k = TruthAt(s);
    k.p_NB += drift.At(s) - (t >= kOutageEndS ? drift.At(kOutageEndS) : Eigen::Vector3d::Zero());
    return k;
  };
  const Matrix6d link_cov =
      (Eigen::Matrix<double, 6, 1>() << 0.1, 0.1, 0.02, 1e-6, 1e-6, 1e-6).finished().asDiagonal();
  std::vector<double> keyframes;
  std::vector<PoseSample> written;
  Flown f;
  double filter_sq = 0.0;
  int n_outage = 0;
  const double dt = 0.01;
  std::optional<LiveOutput> previous;
  for (int i = 0; i * dt <= kEndS; ++i) {
    const double t = i * dt;
    be.OnImu({FromSeconds(t), Eigen::Vector3d::Zero(), Eigen::Vector3d(0.0, 0.0, -9.81)});
    if (i % static_cast<int>(kKeyframeS / dt) == 0) {
      keyframes.push_back(t);
      if (keyframes.size() == 1) {
        KeyframeStart s;
        s.pose = filter_at(t, t);
        s.cov = 0.01 * Matrix6d::Identity();
        be.OnKeyframeStart(s);
      }
      if (keyframes.size() >= 3) {  // keyframe k-2 leaves: its link to k-1
        const double a = keyframes[keyframes.size() - 3], b = keyframes[keyframes.size() - 2];
        KeyframeLink l;
        l.from = filter_at(a, t);
        l.to = filter_at(b, t);
        l.relative = Between(TruthAt(a), TruthAt(b));
        l.relative.dp_B += drift.At(b) - drift.At(a);  // the visual-inertial relative motion
        l.relative.cov = link_cov;
        be.OnKeyframeLink(l);
      }
    }
    const double k = keyframes.back();
    if (i % 20 == 0 && (t < kOutageStartS || t >= kOutageEndS)) {
      AnchoredFix fx;
      fx.t_ns = FromSeconds(t);
      fx.anchor_t_ns = FromSeconds(k);
      const KeyframePose kf = filter_at(k, t);
      fx.offset_N = TruthAt(t).p_NB - kf.p_NB;
      fx.z_N = TruthAt(t).p_NB + 1.0 * rng.NormalVector<3>();
      fx.R = Eigen::Matrix3d::Identity();
      be.OnAnchoredFix(fx);
    }
    const KeyframePose x = filter_at(t, t);
    if (i % 10 == 0) {
      EstimateSample e;
      e.t_ns = FromSeconds(t);
      e.p_NB = x.p_NB;
      e.v_N = Eigen::Vector3d(25.0, 0.0, 0.0);
      be.AddEstimate(e, filter_at(k, t));
      ++f.estimates;
      if (t >= kOutageStartS && t < kOutageEndS) {
        filter_sq += (x.p_NB - TruthAt(t).p_NB).squaredNorm();
        ++n_outage;
      }
    }
    NavOutput out;
    out.estimate.t_ns = FromSeconds(t);
    out.estimate.p_NB = x.p_NB;
    out.estimate.v_N = Eigen::Vector3d(25.0, 0.0, 0.0);
    out.keyframe = filter_at(k, t);
    const LiveOutput live = be.Live(out);
    if (previous) {
      f.max_live_step_m =
          std::max(f.max_live_step_m,
                   (live.p_NB - previous->p_NB - 25.0 * dt * Eigen::Vector3d::UnitX()).norm());
    }
    previous = live;
    be.Step();
    be.TakeWritten(&written);
  }
  f.written_before_end = written.size();
  be.Finish();
  be.TakeWritten(&written);
  double written_sq = 0.0;
  for (std::size_t j = 0; j < written.size(); ++j) {
    if (j > 0 && written[j].t_ns <= written[j - 1].t_ns) f.in_order = false;
    const double t = ToSeconds(written[j].t_ns);
    if (t >= kOutageStartS && t < kOutageEndS) {
      written_sq += (written[j].p_NB - TruthAt(t).p_NB).squaredNorm();
    }
  }
  f.filter_rms_outage = std::sqrt(filter_sq / n_outage);
  f.written_rms_outage = std::sqrt(written_sq / n_outage);
  f.resets = previous->reset_counter;
  f.correction_left_end_m = previous->correction_left_m;
  f.written_all = written;
  f.solves = be.stats().solves;
  f.window_max = be.stats().window_max;
  f.imu_held_max = be.stats().imu_held_max;
  if (std::getenv("VIGIL_DEBUG_BACKEND")) {
    const SmootherStats st = be.stats();
    std::fprintf(stderr, "keyframes %lld fixes %lld orphaned %lld solves %lld\n",
                 (long long)st.keyframes, (long long)st.fixes, (long long)st.fixes_orphaned,
                 (long long)st.solves);
    for (std::size_t j = 0; j < written.size(); j += 500) {
      const double t = ToSeconds(written[j].t_ns);
      std::fprintf(stderr, "t %.0f written err %.2f filter drift %.2f\n", t,
                   (written[j].p_NB - TruthAt(t).p_NB).norm(),
                   (filter_at(t, t).p_NB - TruthAt(t).p_NB).norm());
    }
  }
  return f;
}

}  // namespace vigil::test
