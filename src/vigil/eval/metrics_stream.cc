#include "vigil/eval/metrics_stream.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/eval/metrics.h"

namespace vigil {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Fraction(TimeNs t, TimeNs a, TimeNs c) {
  return static_cast<double>(t - a) / static_cast<double>(c - a);
}

}  // namespace

// ---- ErrorStream ----------------------------------------------------------------------------

ErrorStream::ErrorStream(const Eigen::Vector3d& g_N) : g_hat_(GravityDirection(g_N)) {}

ErrorStream::Paired ErrorStream::Pair(const EstimateSample& est, const TruthSample& a, double D_a,
                                      const TruthSample* c) const {
  // The arithmetic of ComputeErrors and InterpolateTruth, so that the figures are identical.
  Paired out;
  out.estimate = est;
  const double frac = c ? Fraction(est.t_ns, a.t_ns, c->t_ns) : 0.0;
  Eigen::Vector3d p_NB = a.p_NB;
  Eigen::Vector3d v_N = a.v_N;
  Eigen::Quaterniond q_BN = a.q_BN;
  double d = D_a;
  TruthSample& s = out.truth;
  s = a;
  s.t_ns = est.t_ns;
  if (c && frac > 0.0) {
    p_NB = (1.0 - frac) * a.p_NB + frac * c->p_NB;
    v_N = (1.0 - frac) * a.v_N + frac * c->v_N;
    q_BN = a.q_BN.slerp(frac, c->q_BN);
    d += frac * Horizontal(c->p_NB - a.p_NB, g_hat_).norm();
    s.p_NB = p_NB;
    s.v_N = v_N;
    s.q_BN = q_BN.normalized();
    s.beta_a = (1.0 - frac) * a.beta_a + frac * c->beta_a;
    s.beta_w = (1.0 - frac) * a.beta_w + frac * c->beta_w;
  }
  out.error = ErrorAt(est, p_NB, v_N, q_BN, d, g_hat_);
  return out;
}

void ErrorStream::Drain(std::vector<Paired>& out) {
  while (!pending_.empty()) {
    const EstimateSample& e = pending_.front();
    if (!first_ || !last_) return;
    if (e.t_ns < first_->t_ns) {  // before the truth's span: skipped, as ComputeErrors does
      pending_.pop_front();
      continue;
    }
    if (e.t_ns == last_->t_ns) {
      out.push_back(Pair(e, *last_, D_, nullptr));
    } else if (e.t_ns > last_->t_ns) {
      return;  // waits for the next truth sample
    } else if (prev_ && e.t_ns >= prev_->t_ns) {
      out.push_back(Pair(e, *prev_, prev_D_, e.t_ns == prev_->t_ns ? nullptr : &*last_));
    } else {
      throw InputError("ErrorStream: estimate at " + std::to_string(e.t_ns) +
                       " ns arrived after the truth had moved two samples past it");
    }
    pending_.pop_front();
  }
}

std::vector<ErrorStream::Paired> ErrorStream::AddTruth(const TruthSample& truth) {
  std::vector<Paired> out;
  if (last_ && truth.t_ns <= last_->t_ns) {
    throw InputError("metrics: truth sample at t_ns " + std::to_string(truth.t_ns) +
                     " is not later than the one before");
  }
  if (last_) {
    prev_ = last_;
    prev_D_ = D_;
    D_ += Horizontal(truth.p_NB - last_->p_NB, g_hat_).norm();
  } else {
    first_ = truth;
  }
  last_ = truth;
  Drain(out);
  return out;
}

std::vector<ErrorStream::Paired> ErrorStream::AddEstimate(const EstimateSample& estimate) {
  std::vector<Paired> out;
  if (first_ && estimate.t_ns < first_->t_ns) return out;
  pending_.push_back(estimate);
  Drain(out);
  return out;
}

std::vector<ErrorStream::Paired> ErrorStream::Finish() {
  std::vector<Paired> out;
  Drain(out);
  pending_.clear();  // after the truth's span: skipped
  return out;
}

// ---- MetricsAccumulator ---------------------------------------------------------------------

void MetricsAccumulator::Bucket::Add(const ErrorSample& e) {
  if (std::isfinite(e.nees_pos)) sp += e.nees_pos, ++np;
  if (std::isfinite(e.nees_att)) sa += e.nees_att, ++na;
  if (std::isfinite(e.e2d_m)) se += e.e2d_m * e.e2d_m, ++ne;
}

MetricsAccumulator::MetricsAccumulator(const Eigen::Vector3d& g_N, TimeNs t_data_start_ns,
                                       TimeNs t_run_start_ns)
    : g_hat_(GravityDirection(g_N)),
      t_data_start_ns_(t_data_start_ns),
      t_run_start_ns_(t_run_start_ns) {}

void MetricsAccumulator::OnEstimateTime(TimeNs t_ns) {
  if (!estimate_first_ns_) estimate_first_ns_ = t_ns;
  estimate_last_ns_ = t_ns;
}

void MetricsAccumulator::OnTruth(const TruthSample& truth) {
  if (truth_last_) {
    truth_prev_ = truth_last_;
    D_prev_ = D_last_;
    D_last_ += Horizontal(truth.p_NB - truth_last_->p_NB, g_hat_).norm();
  } else {
    truth_first_ = truth;
  }
  truth_last_ = truth;
  ResolvePathTarget();
}

void MetricsAccumulator::ResolvePathTarget() {
  // The path length at the time of GPS loss (metrics.cc PathAt), as the truth passes it.
  if (!fixes_ || path_at_target_m_ || !truth_first_) return;
  if (!path_target_ns_) {
    const double loss_s = ToSeconds(fix_last_ns_ - t_data_start_ns_);
    path_target_ns_ = truth_first_->t_ns + FromSeconds(loss_s);
  }
  const TimeNs t = *path_target_ns_;
  if (t == truth_last_->t_ns) {
    path_at_target_m_ = D_last_;
  } else if (truth_prev_ && t >= truth_prev_->t_ns && t < truth_last_->t_ns) {
    const double frac = Fraction(t, truth_prev_->t_ns, truth_last_->t_ns);
    const double step = Horizontal(truth_last_->p_NB - truth_prev_->p_NB, g_hat_).norm();
    path_at_target_m_ = frac == 0.0 ? D_prev_ : D_prev_ + frac * step;
  }
}

void MetricsAccumulator::OnError(const ErrorSample& e) {
  ++n_errors_;
  last_error_ = e;
  e2d_max_ = std::max(e2d_max_, e.e2d_m);
  sum_sq_ += e.err_p_N.squaredNorm();
  if (std::isfinite(e.nees_pos)) nees_pos_sum_ += e.nees_pos, ++nees_pos_n_;
  if (std::isfinite(e.nees_att)) nees_att_sum_ += e.nees_att, ++nees_att_n_;
  const double since_start_s = ToSeconds(e.t_ns - t_run_start_ns_);
  if (since_start_s > 0.0) after_start_.Add(e);
  if (fixes_ > 0 && since_start_s > ToSeconds(fix_last_ns_ - t_data_start_ns_)) {
    after_last_fix_.Add(e);
  }
  // RPE per 100 m (metrics.cc): each sample pairs with the first later one 100 m further.
  while (!rpe_.empty() && e.d_m - rpe_.front().d_m >= 100.0) {
    rpe_sum_ += Horizontal(e.err_p_N - rpe_.front().err_p_N, g_hat_).norm();
    ++rpe_n_;
    rpe_.pop_front();
  }
  rpe_.push_back({e.d_m, e.err_p_N});
}

void MetricsAccumulator::OnUpdate(const UpdateReport& u) {
  if (u.kind == MeasurementKind::kZupt && u.accepted) ++zupt_;
  CountAirDataUpdate(u, air_);
  if (u.kind != MeasurementKind::kGpsPosition) return;
  if (u.accepted) {
    ++accepted_;
    if (std::isfinite(u.nis)) nis_sum_ += u.nis, ++nis_n_;
  } else {
    ++rejected_;
  }
}

void MetricsAccumulator::OnGpsFix(TimeNs t_ns) {
  if (fixes_ == 0) fix_first_ns_ = t_ns;
  fix_last_ns_ = t_ns;
  ++fixes_;
  after_last_fix_ = Bucket{};
  path_target_ns_.reset();
  path_at_target_m_.reset();
  ResolvePathTarget();
}

Metrics MetricsAccumulator::Finish(TimeNs t_end_ns, bool fuse_gps) {
  Metrics m;
  if (truth_first_) {
    m.flight_s = ToSeconds(truth_last_->t_ns - truth_first_->t_ns);
  } else if (estimate_first_ns_) {
    m.flight_s = ToSeconds(estimate_last_ns_ - *estimate_first_ns_);
  }
  m.distance_m = truth_first_ ? D_last_ : kNaN;

  // GpsLossTime (pipeline/run.cc) over the fixes seen; 0 when GPS is not fused.
  double loss_s = 0.0;
  if (fuse_gps && fixes_ > 0) {
    const TimeNs interval = fixes_ > 1
                                ? (fix_last_ns_ - fix_first_ns_) / static_cast<TimeNs>(fixes_ - 1)
                                : kNsPerSecond;
    loss_s =
        t_end_ns - fix_last_ns_ <= 2 * interval ? kNaN : ToSeconds(fix_last_ns_ - t_data_start_ns_);
  }
  m.gps_loss_t_s = loss_s;

  m.drift_pct_final = m.drift_pct_from_gps_loss = m.e2d_final_m = m.e2d_max_m = kNaN;
  m.e3d_final_m = m.ate_m = m.rpe_100m_m = kNaN;
  if (last_error_) {
    const ErrorSample& last = *last_error_;
    m.drift_pct_final = last.drift_pct;
    m.e2d_final_m = last.e2d_m;
    m.e3d_final_m = last.err_p_N.norm();
    m.e2d_max_m = e2d_max_;
    m.ate_m = std::sqrt(sum_sq_ / static_cast<double>(n_errors_));
    if (std::isfinite(loss_s) && truth_first_) {
      const TimeNs t_loss = truth_first_->t_ns + FromSeconds(loss_s);
      if (t_loss >= truth_first_->t_ns && t_loss < last.t_ns) {
        // With fixes the path was taken as the truth passed the loss; without, the loss is at
        // the truth's start (path 0).
        const bool from_fix = fuse_gps && fixes_ > 0;
        ResolvePathTarget();
        const double at_loss = !from_fix ? 0.0 : path_at_target_m_ ? *path_at_target_m_ : D_last_;
        const double flown = last.d_m - at_loss;
        if (flown >= 1e-9) m.drift_pct_from_gps_loss = 100.0 * last.e2d_m / flown;
      }
    }
    if (rpe_n_ > 0) m.rpe_100m_m = rpe_sum_ / rpe_n_;
  }
  m.nees_pos_mean = nees_pos_n_ > 0 ? nees_pos_sum_ / nees_pos_n_ : kNaN;
  m.nees_att_mean = nees_att_n_ > 0 ? nees_att_sum_ / nees_att_n_ : kNaN;
  m.nis_gps_mean = nis_n_ > 0 ? nis_sum_ / nis_n_ : kNaN;
  m.gps_fixes_accepted = accepted_;
  m.gps_fixes_rejected = rejected_;
  m.zupt_updates = zupt_;
  m.baro_updates_accepted = air_.baro_updates_accepted;
  m.baro_updates_rejected = air_.baro_updates_rejected;
  m.airspeed_updates_accepted = air_.airspeed_updates_accepted;
  m.airspeed_updates_rejected = air_.airspeed_updates_rejected;
  m.mag_updates_accepted = air_.mag_updates_accepted;
  m.mag_updates_rejected = air_.mag_updates_rejected;
  m.sideslip_updates_accepted = air_.sideslip_updates_accepted;
  m.sideslip_updates_rejected = air_.sideslip_updates_rejected;
  m.map_fixes_accepted = air_.map_fixes_accepted;
  m.map_fixes_rejected = air_.map_fixes_rejected;
  m.map_nis_mean = air_.map_nis_mean;

  const Bucket& after = fuse_gps && fixes_ > 0 ? after_last_fix_ : after_start_;
  const bool lost = std::isfinite(loss_s);
  m.nees_pos_mean_after_gps_loss = lost && after.np > 0 ? after.sp / after.np : kNaN;
  m.nees_att_mean_after_gps_loss = lost && after.na > 0 ? after.sa / after.na : kNaN;
  m.e2d_rms_after_gps_loss_m = lost && after.ne > 0 ? std::sqrt(after.se / after.ne) : kNaN;
  return m;
}

// ---- PosYawAlignment ------------------------------------------------------------------------

PosYawAlignment::PosYawAlignment(const Eigen::Vector3d& g_N) : g_hat_(GravityDirection(g_N)) {}

void PosYawAlignment::Add(const Eigen::Vector3d& p_est, const Eigen::Vector3d& p_true) {
  ++n_;
  sum_est_ += p_est;
  sum_true_ += p_true;
  sum_cross_ += p_true * p_est.transpose();
}

Eigen::Matrix3d PosYawAlignment::R() const {
  if (n_ < 2) return Eigen::Matrix3d::Identity();
  // Σ (p - μ)ᵀ R (p̂ - μ̂) = tr(R Hᵀ), H = Σ (p - μ)(p̂ - μ̂)ᵀ; with R = cos ψ I + sin ψ [g]× +
  // (1 - cos ψ) g gᵀ this is const + cos ψ (tr H - gᵀHg) + sin ψ Σ [g]×_ij H_ij.
  const double n = static_cast<double>(n_);
  const Eigen::Matrix3d H = sum_cross_ - sum_true_ * sum_est_.transpose() / n;
  const Eigen::Matrix3d G = Skew(g_hat_);
  const double a = H.trace() - g_hat_.dot(H * g_hat_);
  const double b = (G.array() * H.array()).sum();
  const double psi = std::atan2(b, a);
  return std::cos(psi) * Eigen::Matrix3d::Identity() + std::sin(psi) * G +
         (1.0 - std::cos(psi)) * g_hat_ * g_hat_.transpose();
}

Eigen::Vector3d PosYawAlignment::t() const {
  if (n_ < 2) return n_ == 1 ? Eigen::Vector3d(sum_true_ - sum_est_) : Eigen::Vector3d::Zero();
  const double n = static_cast<double>(n_);
  return sum_true_ / n - R() * sum_est_ / n;
}

EstimateSample AlignEstimate(const EstimateSample& e, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& t) {
  EstimateSample a = e;
  a.p_NB = R * e.p_NB + t;
  a.v_N = R * e.v_N;
  // R_NB ← R R_NB, so R_BN ← R_BN Rᵀ; the body-frame attitude covariance is unchanged.
  a.q_BN = (e.q_BN * Eigen::Quaterniond(R.transpose())).normalized();
  a.P_p = R * e.P_p * R.transpose();
  a.P_v_N = R * e.P_v_N * R.transpose();
  return a;
}

}  // namespace vigil
