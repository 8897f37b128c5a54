#include "vigil/navigator/zupt_detector.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "vigil/core/error.h"
#include "vigil/core/stats.h"
#include "vigil/core/validate.h"

namespace vigil {

void ZuptOptions::Validate(const std::string& where) const {
  RequirePositiveDuration(window_s, where, "window_s");
  RequirePositiveDuration(interval_s, where, "interval_s");
  RequirePositive(imu_std_factor, where, "imu_std_factor");
  RequirePositive(flow_sigma_factor, where, "flow_sigma_factor");
  if (min_tracks < 1) {
    throw InputError(where + ".min_tracks must be >= 1, got " + std::to_string(min_tracks));
  }
  RequirePositive(max_gps_speed_mps, where, "max_gps_speed_mps");
  RequirePositive(velocity_sigma_mps, where, "velocity_sigma_mps");
  if (!(gate_probability > 0.0 && gate_probability <= 1.0)) {
    throw InputError(where + ".gate_probability must be in (0, 1], got " +
                     std::to_string(gate_probability));
  }
}

ZuptDetector::ZuptDetector(const ZuptOptions& options, double accel_noise_density,
                           double gyro_noise_density, std::optional<double> focal_px,
                           double pixel_sigma_px, double gps_valid_s)
    : o_(options),
      na_(accel_noise_density),
      ng_(gyro_noise_density),
      focal_px_(focal_px),
      pixel_sigma_px_(pixel_sigma_px),
      gps_valid_s_(gps_valid_s) {
  o_.Validate("navigator.zupt");
}

void ZuptDetector::Reset() {
  imu_.clear();
  frames_.clear();
  flow_t_ns_ = -1;
  last_fix_.reset();
  gps_moving_t_ns_ = -1;
  w_sum_.setZero();
  w_n_ = 0;
}

void ZuptDetector::OnImu(const ImuSample& imu) {
  imu_.push_back(imu);
  while (!imu_.empty() && ToSeconds(imu.t_ns - imu_.front().t_ns) > o_.window_s) imu_.pop_front();
  w_sum_ += imu.w_B;
  ++w_n_;
}

void ZuptDetector::OnFrame(const CameraFrame& frame) {
  if (!focal_px_) return;
  Frame f;
  f.t_ns = frame.t_ns;
  f.xn.reserve(frame.features.size());
  for (const FeatureObservation& o : frame.features) f.xn.emplace_back(o.id, o.xn);
  std::sort(f.xn.begin(), f.xn.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  while (!frames_.empty() && ToSeconds(f.t_ns - frames_.front().t_ns) > o_.window_s) {
    frames_.pop_front();
  }
  // Flow against the oldest frame of the window, when it spans at least half of it. No
  // derotation: a rotation shows as flow, so turning on the spot never passes for rest.
  if (!frames_.empty() && ToSeconds(f.t_ns - frames_.front().t_ns) >= 0.5 * o_.window_s) {
    const Frame& ref = frames_.front();
    std::vector<double> d;
    auto a = ref.xn.begin();
    for (const auto& [id, xn] : f.xn) {
      while (a != ref.xn.end() && a->first < id) ++a;
      if (a != ref.xn.end() && a->first == id) d.push_back((xn - a->second).norm() * *focal_px_);
    }
    if (static_cast<int>(d.size()) >= o_.min_tracks) {
      flow_px_ = UpperMedian(std::move(d));
      flow_still_ = flow_px_ <= o_.flow_sigma_factor * std::sqrt(2.0) * pixel_sigma_px_;
      flow_t_ns_ = f.t_ns;
    }
  }
  frames_.push_back(std::move(f));
}

void ZuptDetector::OnGps(const GpsFix& fix) {
  double speed = 0.0, sigma = 0.0;
  bool known = false;
  if (fix.v_N) {
    speed = fix.v_N->norm();
    sigma = std::sqrt(fix.R_v.trace() / 3.0);
    known = true;
  } else if (last_fix_ && fix.t_ns > last_fix_->t_ns) {
    const double dt = ToSeconds(fix.t_ns - last_fix_->t_ns);
    speed = (fix.p_N - last_fix_->p_N).norm() / dt;
    sigma = std::sqrt((fix.R_p.trace() + last_fix_->R_p.trace()) / 3.0) / dt;
    known = true;
  }
  if (known && speed - 3.0 * sigma > o_.max_gps_speed_mps) gps_moving_t_ns_ = fix.t_ns;
  last_fix_ = fix;
}

ZuptDecision ZuptDetector::Decide(TimeNs t_ns) const {
  ZuptDecision d;
  if (gps_moving_t_ns_ >= 0 && ToSeconds(t_ns - gps_moving_t_ns_) <= gps_valid_s_) {
    d.moving = true;
    d.cue = ZuptCue::kGps;
    return d;
  }
  if (flow_t_ns_ >= 0 && ToSeconds(t_ns - flow_t_ns_) <= o_.window_s) {
    d.cue = ZuptCue::kCamera;
    d.stationary = flow_still_;
    d.moving = !flow_still_;
    // A rotation the flow threshold lets through, spread over the window.
    d.rate_bound_rps =
        o_.flow_sigma_factor * std::sqrt(2.0) * pixel_sigma_px_ / (*focal_px_ * o_.window_s);
    return d;
  }
  if (focal_px_) return d;  // a camera, but no decision yet: neither rest nor motion
  // IMU: the window must be (nearly) full.
  if (imu_.size() < 3 || ToSeconds(imu_.back().t_ns - imu_.front().t_ns) < 0.9 * o_.window_s) {
    return d;
  }
  Eigen::Vector3d sf = Eigen::Vector3d::Zero(), sf2 = sf, sw = sf, sw2 = sf;
  for (const ImuSample& s : imu_) {
    sf += s.a_B;
    sf2 += s.a_B.cwiseProduct(s.a_B);
    sw += s.w_B;
    sw2 += s.w_B.cwiseProduct(s.w_B);
  }
  const double n = static_cast<double>(imu_.size());
  const Eigen::Vector3d mf = sf / n, mw = sw / n;
  const double f_std = (sf2 / n - mf.cwiseProduct(mf)).cwiseMax(0.0).cwiseSqrt().maxCoeff();
  const double w_std = (sw2 / n - mw.cwiseProduct(mw)).cwiseMax(0.0).cwiseSqrt().maxCoeff();
  const double dt = ToSeconds(imu_.back().t_ns - imu_.front().t_ns) / (n - 1.0);
  const double rate = 1.0 / dt;
  d.cue = ZuptCue::kImu;
  d.stationary = f_std <= o_.imu_std_factor * na_ * std::sqrt(rate) &&
                 w_std <= o_.imu_std_factor * ng_ * std::sqrt(rate);
  d.moving = !d.stationary;
  return d;
}

int ZuptDetector::TakeRateMean(Eigen::Vector3d* mean, Eigen::Vector3d* var_of_mean) {
  const int n = imu_.size() >= 2 ? w_n_ : 0;  // no spread from fewer samples
  if (n > 0) {
    *mean = w_sum_ / n;
    // The per-sample variance from the whole window (Bessel-corrected; more samples than the
    // interval, so the estimated variance scatters less): white noise at rest, vibration on a
    // multirotor's frame. The white-noise model only when the window is too short to tell.
    const int m = static_cast<int>(imu_.size());
    Eigen::Vector3d var = Eigen::Vector3d::Zero();
    if (m >= 10) {
      Eigen::Vector3d s = Eigen::Vector3d::Zero(), s2 = Eigen::Vector3d::Zero();
      for (const ImuSample& x : imu_) {
        s += x.w_B;
        s2 += x.w_B.cwiseProduct(x.w_B);
      }
      const Eigen::Vector3d mu = s / m;
      var = ((s2 - m * mu.cwiseProduct(mu)) / (m - 1.0)).cwiseMax(0.0);
    } else {
      const double dt = ToSeconds(imu_.back().t_ns - imu_.front().t_ns) / (m - 1.0);
      var.setConstant(ng_ * ng_ / dt);
    }
    *var_of_mean = var / n;
  }
  w_sum_.setZero();
  w_n_ = 0;
  return n;
}

}  // namespace vigil
