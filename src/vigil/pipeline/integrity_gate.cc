// GPS gatekeepers around IntegrityMonitor and BaselineGate (see integrity_gate.h).
#include "vigil/pipeline/integrity_gate.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/core/validate.h"
#include "vigil/estimator/map_update.h"
#include "vigil/eval/metrics.h"
#include "vigil/integrity/spoof_tests.h"

namespace vigil {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using I = ErrorIndex;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using Matrix36d = Eigen::Matrix<double, 3, 6>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

bool IsInvalid(const IntegrityRecord& r) { return r.event == IntegrityEvent::kInvalid; }

/// ∂(antenna position)/∂[δp, δθ] of math.md (7.1): [I | Rᵀ[ℓ]_×].
Matrix36d AntennaJacobian(const Eigen::Quaterniond& q_BN, const Vector3d& lever_arm_B) {
  Matrix36d J;
  J << Matrix3d::Identity(), q_BN.toRotationMatrix().transpose() * Skew(lever_arm_B);
  return J;
}

Vector3d AntennaPosition(const Vector3d& p_NB, const Eigen::Quaterniond& q_BN,
                         const Vector3d& lever_arm_B) {
  return p_NB + q_BN.toRotationMatrix().transpose() * lever_arm_B;
}

/// The [δp, δθ] × [δp, δθ] block of P between the blocks starting at rows a_p, a_th and columns
/// b_p, b_th.
Matrix6d PoseBlock(const MatrixXd& P, int a_p, int a_th, int b_p, int b_th) {
  Matrix6d B;
  B << P.block<3, 3>(a_p, b_p), P.block<3, 3>(a_p, b_th), P.block<3, 3>(a_th, b_p),
      P.block<3, 3>(a_th, b_th);
  return B;
}

}  // namespace

void IntegrityRunOptions::Validate(const std::string& where) const {
  RequireDuration(reseed_period_s, where, "reseed_period_s");
  RequireDuration(reseed_warmup_s, where, "reseed_warmup_s");
  RequireDuration(ramp_after_gap_s, where, "ramp_after_gap_s");
  RequireInRange(ramp_initial_factor, 1.0, 1e6, where, "ramp_initial_factor");
  RequireInRange(ramp_fixes, 0, 1e6, where, "ramp_fixes");
  RequireInRange(jamming_sigma_factor, 1.0, 1e6, where, "jamming_sigma_factor");
  RequireInRange(restore_evidence_fixes, 1, 1000, where, "restore_evidence_fixes");
  RequireInRange(health_prove_probability, 0.01, 0.999999, where, "health_prove_probability");
  RequireInRange(restore_evidence_alpha, 1e-12, 0.49, where, "restore_evidence_alpha");
  RequireDuration(vio_inflation_time_s, where, "vio_inflation_time_s");
  RequireDuration(t3_settle_s, where, "t3_settle_s");
  RequirePositiveDuration(health_window_s, where, "health_window_s");
  RequirePositive(health_alpha, where, "health_alpha");
  RequireInRange(health_alpha, 0.0, 0.5, where, "health_alpha");
  RequirePositiveDuration(health_max_blind_s, where, "health_max_blind_s");
  RequireInRange(health_blind_keyframes, 1, 1000, where, "health_blind_keyframes");
  RequireInRange(health_min_fixes, 1, 100000, where, "health_min_fixes");
  RequirePositiveDuration(readmit_window_s, where, "readmit_window_s");
  monitor_vio.Validate(where + ".monitor_vio");
  tests.Validate(where);
}

void MonitorVioOptions::Validate(const std::string& where) const {
  if (keyframe_distance_m != 0.0) {
    RequireInRange(keyframe_distance_m, 1e-3, 1e4, where, "keyframe_distance_m");
  }
  if (keyframe_max_interval_s != -1.0) {
    RequireDuration(keyframe_max_interval_s, where, "keyframe_max_interval_s");
  }
  RequireInRange(max_clones, 0, 200, where, "max_clones");
  RequireInRange(max_slam_features, -1, 1000, where, "max_slam_features");
  RequireInRange(update_every_keyframes, 0, 100, where, "update_every_keyframes");
  RequireInRange(max_features_per_update, 0, 100000, where, "max_features_per_update");
  if (pause_without_fixes_s != 0.0) {
    RequireDuration(pause_without_fixes_s, where, "pause_without_fixes_s");
  }
}

VisualOptions MonitorVioOptions::Visual(const VisualOptions& navigation) const {
  VisualOptions v = navigation;
  if (keyframe_distance_m > 0.0) v.keyframe_distance_m = keyframe_distance_m;
  if (keyframe_max_interval_s >= 0.0) v.keyframe_max_interval_s = keyframe_max_interval_s;
  if (max_slam_features >= 0) v.max_slam_features = max_slam_features;
  if (update_every_keyframes > 0) v.update_every_keyframes = update_every_keyframes;
  if (max_features_per_update > 0) v.max_features_per_update = max_features_per_update;
  return v;
}

const char* ToString(MonitorHealth health) {
  switch (health) {
    case MonitorHealth::kUnproven:
      return "unproven";
    case MonitorHealth::kHealthy:
      return "healthy";
    case MonitorHealth::kDegraded:
      return "degraded";
  }
  return "unknown";
}

IntegrityMode ResolveIntegrityMode(const IntegrityRunOptions& options, const EstimatorOptions& eo,
                                   const Dataset& data) {
  if (options.mode != IntegrityMode::kAuto) return options.mode;
  const bool visual =
      eo.visual.mode != VisualMode::kNone && !data.frames.empty() && data.camera.has_value();
  return visual ? IntegrityMode::kMonitor : IntegrityMode::kNone;
}

std::unique_ptr<GpsGatekeeper> MakeIntegrityGate(const Dataset& data, Config* config) {
  config->integrity.Validate("integrity");
  // One slot of the monitor's window holds the T2 clone: the rest must hold a usable track.
  const int monitor_clones = config->integrity.monitor_vio.MaxClones(config->estimator.max_clones);
  if (monitor_clones < config->estimator.visual.min_clones_per_feature + 1) {
    throw InputError("integrity.monitor_vio.max_clones: the monitor's window of " +
                     std::to_string(monitor_clones) +
                     " clones needs at least estimator.visual.min_clones_per_feature + 1 (" +
                     std::to_string(config->estimator.visual.min_clones_per_feature + 1) + ")");
  }
  const IntegrityMode mode = ResolveIntegrityMode(config->integrity, config->estimator, data);
  // The baseline decides alone: the navigation filter's own χ² gate would hide its behaviour.
  if (mode == IntegrityMode::kBaseline) config->estimator.gps.gate_probability = 1.0;
  return std::make_unique<IntegrityGate>(config->integrity, mode, data);
}

bool IsAlarm(const IntegrityRecord& record, const IntegrityRecord* previous) {
  if (record.event == IntegrityEvent::kSpoofing || record.jamming) return true;
  return record.event == IntegrityEvent::kGate && (previous == nullptr || previous->fuse);
}

void ComputeIntegrityMetrics(const std::vector<IntegrityRecord>& records,
                             const std::vector<GpsFix>& gps, const std::vector<bool>& attacked,
                             const std::vector<ErrorSample>& errors, Metrics& metrics) {
  metrics.gps_attack_detected = 0;
  metrics.gps_detect_delay_s = kNaN;
  metrics.e2d_max_during_attack_m = kNaN;
  metrics.gps_false_alarms = 0;
  metrics.gps_refused_s = 0.0;
  metrics.gps_readmissions = 0;
  {
    // A refused fix stands for the interval since the previous valid fix.
    std::optional<TimeNs> previous_t;
    for (const IntegrityRecord& r : records) {
      if (IsInvalid(r)) continue;
      if (!r.fuse && previous_t) metrics.gps_refused_s += ToSeconds(r.t_ns - *previous_t);
      if (r.event == IntegrityEvent::kReadmitted) ++metrics.gps_readmissions;
      previous_t = r.t_ns;
    }
  }
  std::map<TimeNs, bool> label;  // first fix of a timestamp wins (duplicates are rejected)
  std::optional<TimeNs> start, end;
  for (std::size_t i = 0; i < gps.size() && i < attacked.size(); ++i) {
    label.emplace(gps[i].t_ns, attacked[i]);
    if (!attacked[i]) continue;
    start = start ? std::min(*start, gps[i].t_ns) : gps[i].t_ns;
    end = end ? std::max(*end, gps[i].t_ns) : gps[i].t_ns;
  }
  if (start && gps.size() > 1) {
    *end += (gps.back().t_ns - gps.front().t_ns) / static_cast<TimeNs>(gps.size() - 1);
  }
  const IntegrityRecord* previous = nullptr;
  for (const IntegrityRecord& r : records) {
    if (IsInvalid(r)) continue;
    if (IsAlarm(r, previous)) {
      const auto it = label.find(r.t_ns);
      const bool under_attack = it != label.end() && it->second;
      if (under_attack) {
        if (!metrics.gps_attack_detected) metrics.gps_detect_delay_s = ToSeconds(r.t_ns - *start);
        metrics.gps_attack_detected = 1;
      } else {
        ++metrics.gps_false_alarms;
      }
    }
    previous = &r;
  }
  if (start) {
    double e2d = kNaN;
    for (const ErrorSample& e : errors) {
      if (e.t_ns < *start || e.t_ns > *end) continue;
      e2d = std::isnan(e2d) ? e.e2d_m : std::max(e2d, e.e2d_m);
    }
    metrics.e2d_max_during_attack_m = e2d;
  }
}

IntegrityGate::IntegrityGate(const IntegrityRunOptions& options, IntegrityMode mode,
                             const Dataset& data)
    : options_(options), mode_(mode), data_(data), ramp_index_(options.ramp_fixes) {
  options_.Validate("integrity");
  if (mode_ == IntegrityMode::kAuto) {
    throw InputError(
        "integrity.mode: the gate needs a resolved mode (monitor, baseline or none), "
        "got auto (ResolveIntegrityMode)");
  }
}

void IntegrityGate::Initialize() {
  // Deferred to the first fix, after the runner has checked the data (gravity, calibration).
  initialized_ = true;
  const IntegrityOptions& t = options_.tests;
  E_ = TestedSubspace(data_.g_N, t.horizontal_only);
  if (mode_ == IntegrityMode::kMonitor) {
    monitor_.emplace(t, data_.g_N);
    if (!data_.frames.empty() && data_.camera) camera_.emplace(*data_.camera);
  } else if (mode_ == IntegrityMode::kBaseline) {
    baseline_.emplace(t.baseline, data_.g_N, t.horizontal_only,
                      FixLimits{t.min_sigma_m, t.max_sigma_m});
  }
}

void IntegrityGate::Seed(const Estimator& nav, TimeNs t_ns) {
  // math.md §7.2 architecture: the monitor restarts from the navigation filter, state and full
  // covariance (clones included). Its MSCKF restarts with no tracks; the copied clones, which no
  // track references, leave the window as new keyframes come.
  vio_.emplace(nav);
  vio_->SetMaxClones(options_.monitor_vio.MaxClones(nav.options().max_clones));
  vio_->SetCovarianceForm(options_.monitor_vio.covariance_form);
  msckf_.reset();
  if (camera_ && nav.options().visual.mode == VisualMode::kMsckf) {
    msckf_.emplace(options_.monitor_vio.Visual(nav.options().visual), *camera_,
                   data_.pixel_sigma_px);
  }
  visual_fused_ = 0;
  keyframes_at_visual_ = 0;
  clone_t_ns_.reset();
  paused_since_ns_.reset();
  inflation_origin_ns_ = t_ns;
  seed_inflation_ = 1.0;
  last_seed_ns_ = t_ns;
  last_visual_ns_ = t_ns;  // a fresh filter gets the blind time to find features
  passed_since_seed_ = true;
  seed_times_.push_back(t_ns);
}

void IntegrityGate::Degrade(const Estimator& nav, TimeNs t_ns, const std::string& why,
                            bool reseed) {
  health_ = MonitorHealth::kDegraded;
  health_note_ = why;
  t1_blind_alarm_ = false;
  degraded_times_.push_back(t_ns);
  if (reseed) Seed(nav, t_ns);
  monitor_->Reset();
  ClearHealthWindow(t_ns);
}

void IntegrityGate::ClearHealthWindow(std::optional<TimeNs> start_ns) {
  health_start_ns_ = start_ns;
  health_nu_sum_.setZero();
  health_S_sum_.setZero();
  health_n_ = 0;
  health_fixes_ = 0;
  health_nav_nis_sum_ = 0.0;
  health_nav_n_ = 0;
}

void IntegrityGate::UpdateHealth(const Estimator& nav, const IntegrityRecord& r,
                                 const Innovation& monitor, std::optional<double> nav_nis,
                                 bool gps_trusted, bool nav_consistent) {
  // Visual liveness first: a monitor that fuses no feature is inertial-only and its verdicts
  // follow its IMU drift.
  // Visual updates come at keyframes (by distance), so a slow flight fuses seldom: blind means
  // no fused update for health_max_blind_s and over health_blind_keyframes keyframes. A blind
  // monitor is re-seeded once; re-seeding it again would only restart its tracks.
  const bool blind =
      msckf_ && last_visual_ns_ &&
      ToSeconds(r.t_ns - *last_visual_ns_) > options_.health_max_blind_s &&
      msckf_->stats().keyframes - keyframes_at_visual_ >= options_.health_blind_keyframes;
  if (blind) {
    if (!blind_) {
      Degrade(nav, r.t_ns,
              "no visual update for " +
                  std::to_string(ToSeconds(r.t_ns - *last_visual_ns_)).substr(0, 5) + " s",
              /*reseed=*/false);
    }
    blind_ = true;
    return;
  }
  blind_ = false;
  // GPS consistency while GPS is trusted and agrees with the navigation filter: the window's
  // mean innovation against its mean covariance (integrity_options.h health_window_s).
  ++health_fixes_;
  if (gps_trusted && nav_consistent && std::isfinite(r.t1) && monitor.nu.allFinite() &&
      monitor.S.allFinite()) {
    health_nu_sum_ += monitor.nu;
    health_S_sum_ += monitor.S;
    ++health_n_;
  }
  if (gps_trusted && nav_nis && std::isfinite(*nav_nis)) {
    health_nav_nis_sum_ += *nav_nis;
    ++health_nav_n_;
  }
  if (!health_start_ns_) health_start_ns_ = r.t_ns;
  if (ToSeconds(r.t_ns - *health_start_ns_) < options_.health_window_s) return;
  // A window judges the monitor only on enough fixes that agree with navigation: one judged on a
  // few (navigation still converging, or GPS disagreeing with it) proves nothing, and the
  // monitor keeps the health it had.
  const bool conclusive = health_n_ >= options_.health_min_fixes && 2 * health_n_ >= health_fixes_;
  if (conclusive) {
    const double n = static_cast<double>(health_n_);
    const std::optional<Nis> mean = ProjectedNis(health_nu_sum_ / n, health_S_sum_ / n, E_);
    const double threshold = ChiSquareThreshold(options_.health_alpha, monitor_->dof());
    if (mean && mean->T > threshold) {
      Degrade(nav, r.t_ns,
              "monitor inconsistent with GPS: mean innovation NIS " +
                  std::to_string(mean->T).substr(0, 7) + " > " +
                  std::to_string(threshold).substr(0, 6) + " over " + std::to_string(health_n_) +
                  " fixes");
      return;
    }
    // The mean dilutes a monitor that went wrong late in the window: one that, at the window's
    // end, disagrees with GPS that agrees with navigation is not proven (a T1 beyond its gate on
    // a fix both other estimates share is the monitor's error, not the fix's).
    if (gps_trusted && nav_consistent && std::isfinite(r.t1) && r.t1 > monitor_->t1_gate()) {
      Degrade(nav, r.t_ns,
              "monitor disagrees with GPS that agrees with navigation at the end of its health "
              "window: T1 " +
                  std::to_string(r.t1).substr(0, 7));
      return;
    }
    // Proving an unproven or degraded monitor also needs it to agree with GPS at the window's
    // end: a monitor that disagrees now would declare at once on the fix it was proven on.
    const bool agrees_now =
        std::isfinite(r.t1) &&
        r.t1 <= ChiSquareQuantile(options_.health_prove_probability, monitor_->dof());
    // ... and the navigation filter it is seeded from to be consistent with GPS.
    const double nav_dof = static_cast<double>(health_nav_n_ * E_.rows());
    const bool nav_inconsistent =
        options_.health_prove_needs_consistent_navigation && health_nav_n_ > 0 &&
        health_nav_nis_sum_ > ChiSquareQuantile(1.0 - options_.health_alpha, nav_dof);
    if (health_ != MonitorHealth::kHealthy && agrees_now && nav_inconsistent) {
      health_note_ = "navigation inconsistent with GPS: mean NIS " +
                     std::to_string(health_nav_nis_sum_ / health_nav_n_).substr(0, 5) + " over " +
                     std::to_string(health_nav_n_) + " fixes";
    } else if (health_ == MonitorHealth::kHealthy || agrees_now) {
      health_ = MonitorHealth::kHealthy;
      health_note_.clear();
    }
  }
  ClearHealthWindow(r.t_ns);
}

void IntegrityGate::TakeClone(TimeNs t_ns) {
  // The T2 window start: a clone of the monitor's pose (math.md §7.2 "3 extra states"; the
  // Estimator clones [δp, δθ], which also carries a lever arm), kept last in the window.
  if (clone_t_ns_) vio_->MarginalizeClone(vio_->num_clones() - 1);
  vio_->AugmentClone();
  clone_t_ns_ = t_ns;
}

std::optional<IncrementWindow> IntegrityGate::Window(TimeNs t_ns) {
  if (!clone_t_ns_ || !monitor_->WindowComplete(*clone_t_ns_, t_ns)) return std::nullopt;
  const int j = vio_->num_clones() - 1;
  const PoseClone& c = vio_->clones()[j];
  VIGIL_CHECK(c.t_ns == *clone_t_ns_, "IntegrityGate: the T2 clone is not the last clone");
  const MatrixXd P = vio_->Covariance();
  const Vector3d& l = vio_->options().gps.lever_arm_B;
  const int o = I::Clone(j);
  const Matrix36d J_k = AntennaJacobian(vio_->state().q_BN, l);
  const Matrix36d J_km = AntennaJacobian(c.q_BN, l);
  IncrementWindow w;
  w.t_km_ns = c.t_ns;
  w.p_km_N = AntennaPosition(c.p_NB, c.q_BN, l);
  const Matrix6d P_cc =
      PoseBlock(P, o + I::kCloneP, o + I::kCloneTheta, o + I::kCloneP, o + I::kCloneTheta);
  const Matrix6d P_kc = PoseBlock(P, I::kP, I::kTheta, o + I::kCloneP, o + I::kCloneTheta);
  w.P_km_km = J_km * P_cc * J_km.transpose();
  w.P_k_km = J_k * P_kc * J_km.transpose();
  return w;
}

Innovation IntegrityGate::AidedInnovation(const GpsFix& fix, const Estimator& nav) const {
  // math.md (7.1) at the fix time, before fusion: ν = z - (p + Rᵀℓ), S = H P Hᵀ + R_g.
  const NominalState& x = nav.state();
  const Vector3d& l = nav.options().gps.lever_arm_B;
  const Matrix36d H = AntennaJacobian(x.q_BN, l);
  const Matrix15d& P = nav.CoreCovariance();
  const MatrixXd P_full = P;
  Innovation in;
  in.nu = fix.p_N - AntennaPosition(x.p_NB, x.q_BN, l);
  in.S = H * PoseBlock(P_full, I::kP, I::kTheta, I::kP, I::kTheta) * H.transpose() + fix.R_p;
  return in;
}

void IntegrityGate::RecordRejected(const GpsFix& fix, const Innovation& aided,
                                   const std::string& reason) {
  UpdateReport rep;
  rep.t_ns = fix.t_ns;
  rep.kind = MeasurementKind::kGpsPosition;
  rep.innovation = aided.nu;
  rep.S = aided.S;
  rep.dof = 3;
  rep.nis = kNaN;
  if (aided.nu.allFinite() && aided.S.allFinite()) {
    const Eigen::LDLT<Matrix3d> ldlt(aided.S);
    if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
      rep.nis = aided.nu.dot(ldlt.solve(aided.nu));
    }
  }
  rep.gate = kNaN;
  rep.accepted = false;
  rep.reason = "integrity: " + reason;
  reports_.push_back(std::move(rep));
}

void IntegrityGate::CheckJamming(const GpsFix& fix, IntegrityRecord& r) {
  // Stated horizontal σ (RMS over the tested axes) against that of the recent trusted fixes.
  const MatrixXd R_E = E_ * fix.R_p * E_.transpose();
  const double sigma = std::sqrt(R_E.trace() / static_cast<double>(R_E.rows()));
  if (!sigma_ref_m_) {
    sigma_ref_m_ = sigma;
    return;
  }
  const double ratio = sigma / *sigma_ref_m_;
  if (ratio > options_.jamming_sigma_factor) {
    const std::string note = "stated sigma " + std::to_string(ratio).substr(0, 5) + " x the recent";
    r.jamming = !jammed_;
    r.reason = (jammed_ ? r.reason + "; jamming: " + note
                        : "jamming declared (" + note + "); " + r.reason);
    jammed_ = true;
    return;
  }
  if (ratio <= 1.5) {
    jammed_ = false;
    if (r.fuse) *sigma_ref_m_ = 0.95 * *sigma_ref_m_ + 0.05 * sigma;
  }
}

void IntegrityGate::RestoreIfDragged(Estimator& nav, IntegrityRecord& r) {
  // Has the navigation filter been pulled away from the monitor by fixes fused before the alarm?
  // A drag-off moves the velocity first: d = [E(p̂_nav - p̂^V); E(v̂_nav - v̂^V)] with S the sum of
  // both filters' marginal p and v covariances (taken as independent and without the p–v cross
  // terms), against χ²_2m at the T1 gate's α. A clean alarm (nothing spoofed was fused) keeps the
  // navigation filter, whose GPS-aided velocity and attitude are better than the monitor's.
  // Only a healthy monitor is restored from, and only when it is the better estimate: its own
  // (inflated) horizontal uncertainty must be smaller than the pull it would undo; otherwise the
  // restore would swap a dragged estimate for a vaguer one.
  if (health_ != MonitorHealth::kHealthy) return;
  const EstimateSample a = nav.Snapshot();
  const EstimateSample b = vio_->Snapshot();
  const double lambda = MonitorInflation(r.t_ns);
  const int m = static_cast<int>(E_.rows());
  Eigen::VectorXd d(2 * m);
  d << E_ * (a.p_NB - b.p_NB), E_ * (a.v_N - b.v_N);
  MatrixXd S = MatrixXd::Zero(2 * m, 2 * m);
  S.topLeftCorner(m, m) = E_ * (a.P_p + lambda * b.P_p) * E_.transpose();
  S.bottomRightCorner(m, m) = E_ * (a.P_v_N + lambda * b.P_v_N) * E_.transpose();
  const Eigen::LDLT<MatrixXd> ldlt(S);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return;
  const double T = d.dot(ldlt.solve(d));
  if (!(T > ChiSquareThreshold(options_.tests.t1_gate_alpha, 2 * m))) return;
  const double pull2 = (E_ * (a.p_NB - b.p_NB)).squaredNorm();
  if (!(lambda * (E_ * b.P_p * E_.transpose()).trace() < pull2)) return;
  // Navigation's own evidence of a pull: the fused fixes ahead of it along the pull, by more
  // than white innovations give (z = Σ uᵀν / √Σ uᵀSu, one-sided at restore_evidence_alpha).
  if (static_cast<int>(fused_innovations_.size()) < options_.restore_evidence_fixes) return;
  const Eigen::VectorXd u = (E_ * (a.p_NB - b.p_NB)).normalized();
  double sum = 0.0, var = 0.0;
  for (const Innovation& in : fused_innovations_) {
    sum += u.dot(E_ * in.nu);
    var += u.dot(E_ * in.S * E_.transpose() * u);
  }
  const double z_min =
      std::sqrt(ChiSquareQuantile(1.0 - 2.0 * options_.restore_evidence_alpha, 1.0));
  if (!(var > 0.0) || !(sum / std::sqrt(var) > z_min)) {
    r.reason += "; navigation kept (its innovations show no pull: z " +
                std::to_string(var > 0.0 ? sum / std::sqrt(var) : 0.0).substr(0, 5) + ")";
    return;
  }
  // The navigation MSCKF's tracks find the clones by time: clones the monitor took at other
  // keyframes are skipped, and the T2 clone leaves the navigation window as it ages.
  const int nav_clones = nav.options().max_clones;
  const CovarianceForm nav_form = nav.options().covariance_form;
  nav = *vio_;
  // Navigation keeps its own window (the monitor's may be shorter) and covariance form.
  nav.SetMaxClones(nav_clones);
  nav.SetCovarianceForm(nav_form);
  restore_times_.push_back(r.t_ns);
  r.reason +=
      "; navigation restored from the monitor (drag NIS " + std::to_string(T).substr(0, 6) + ")";
}

double IntegrityGate::MonitorInflation(TimeNs t_ns) const {
  // A monitor resumed after a pause holds navigation's covariance, already raised by
  // seed_inflation_ for the gap: only the rest of λ is applied.
  if (last_map_vio_ns_ && *last_map_vio_ns_ > *inflation_origin_ns_) {
    return options_.VioInflation(ToSeconds(t_ns - *last_map_vio_ns_));
  }
  return std::max(1.0,
                  options_.VioInflation(ToSeconds(t_ns - *inflation_origin_ns_)) / seed_inflation_);
}

void IntegrityGate::PauseIfNoFixes(TimeNs t_ns) {
  const double pause_s = options_.monitor_vio.pause_without_fixes_s;
  if (!vio_ || pause_s <= 0.0 || !last_fix_ns_ || ToSeconds(t_ns - *last_fix_ns_) < pause_s) {
    return;
  }
  vio_.reset();
  msckf_.reset();
  clone_t_ns_.reset();
  paused_since_ns_ = *last_fix_ns_;
  ClearHealthWindow(std::nullopt);
  blind_ = false;
}

std::string IntegrityGate::Resume(const Estimator& nav, TimeNs t_ns) {
  // The navigation filter has fused no GPS since last_fused_ns_ (nor a map fix since
  // last_map_nav_ns_): its state is what the monitor would have reached on the same sensors, and
  // its covariance already carries nav_inflation_ of this gap.
  const TimeNs paused_since = *paused_since_ns_;
  Seed(nav, t_ns);
  TimeNs since = last_fused_ns_ ? *last_fused_ns_ : t_ns;
  if (last_map_nav_ns_) since = std::max(since, *last_map_nav_ns_);
  inflation_origin_ns_ = std::min(since, t_ns);
  seed_inflation_ = nav_inflation_;
  last_map_vio_ns_.reset();
  return "monitor resumed from navigation after " +
         std::to_string(ToSeconds(t_ns - paused_since)).substr(0, 5) + " s without fixes";
}

void IntegrityGate::OnMapFix(const MapFix& fix, const UpdateReport& navigation) {
  if (navigation.accepted) last_map_nav_ns_ = fix.t_ns;
  if (mode_ != IntegrityMode::kMonitor || !vio_ || fix.t_ns < vio_->state().t_ns) return;
  if (UpdateMapFix(*vio_, fix).accepted) last_map_vio_ns_ = fix.t_ns;
}

Estimator* IntegrityGate::AirDataMonitor(TimeNs t_ns) {
  if (mode_ != IntegrityMode::kMonitor || !vio_ || !options_.monitor_vio.air_data) return nullptr;
  return t_ns < vio_->state().t_ns ? nullptr : &*vio_;
}

void IntegrityGate::Count(const UpdateReport& report) {
  ++(report.accepted ? air_data_counts_.accepted : air_data_counts_.rejected);
}

void IntegrityGate::OnBaro(const BaroSample& baro) {
  if (Estimator* vio = AirDataMonitor(baro.t_ns)) Count(vio->UpdateBaro(baro));
}

void IntegrityGate::OnAirspeed(const AirspeedSample& airspeed, double pressure_altitude_m,
                               bool sideslip) {
  if (Estimator* vio = AirDataMonitor(airspeed.t_ns)) {
    Count(vio->UpdateAirspeed(airspeed, pressure_altitude_m));
    if (sideslip) Count(vio->UpdateSideslip(airspeed.t_ns));
  }
}

void IntegrityGate::OnMag(const MagSample& mag_B, bool axes_changed) {
  if (!vio_) return;
  if (axes_changed) {
    // What the monitor learnt of the field and the hard iron was in the old axes.
    vio_->RemoveAux(AuxKind::kMagField);
    vio_->RemoveAux(AuxKind::kMagBias);
  }
  if (Estimator* vio = AirDataMonitor(mag_B.t_ns)) {
    for (const UpdateReport& r : vio->UpdateMag(mag_B)) Count(r);
  }
}

void IntegrityGate::OnReinitialise(const Estimator& nav) {
  if (mode_ != IntegrityMode::kMonitor || (!vio_ && !paused_since_ns_)) return;
  const TimeNs t = nav.state().t_ns;
  Seed(nav, t);
  health_ = MonitorHealth::kUnproven;
  health_note_ = "navigation re-initialised";
  monitor_->Reset();
  ClearHealthWindow(std::nullopt);
  blind_ = false;
  nav_consistent_since_ns_.reset();
  previous_t1_passed_ = false;
  t3_settle_from_ns_ = t;  // the new filter converges from its start
  last_fused_ns_.reset();  // no gap inflation or R_g ramp for a filter that has just started
  nav_inflation_ = 1.0;
  ramp_index_ = options_.ramp_fixes;
  fused_innovations_.clear();
}

void IntegrityGate::OnImu(const ImuSample& imu) {
  PauseIfNoFixes(imu.t_ns);
  if (vio_) vio_->Propagate(imu);
}

void IntegrityGate::OnFrame(const CameraFrame& frame) {
  if (!vio_ || !msckf_) return;
  vio_->PropagateTo(frame.t_ns);
  const int n_before = vio_->num_clones();
  const int keyframes_before = msckf_->stats().keyframes;
  msckf_->ProcessFrame(*vio_, frame);
  const long fused = msckf_->stats().features_used + msckf_->stats().slam_updates;
  if (fused > visual_fused_) {
    last_visual_ns_ = frame.t_ns;
    keyframes_at_visual_ = msckf_->stats().keyframes;
  }
  visual_fused_ = fused;
  if (!clone_t_ns_) return;
  // ProcessFrame appends at most one keyframe clone and marginalises from the front: the T2
  // clone, last before, now sits at n_before - 1 - dropped.
  const int appended = msckf_->stats().keyframes - keyframes_before;
  const int dropped = n_before + appended - vio_->num_clones();
  const int j = n_before - 1 - dropped;
  if (j < 0 || vio_->clones()[j].t_ns != *clone_t_ns_) {
    clone_t_ns_.reset();  // the window took it (max_clones < 2): no T2 until the next clone
    return;
  }
  vio_->MoveCloneToBack(j);
}

bool IntegrityGate::ShouldFuse(const GpsFix& fix, Estimator& nav) {
  fused_itself_ = false;
  if (mode_ == IntegrityMode::kNone) return true;
  if (!initialized_) Initialize();
  // Resumed before this fix's gap inflation of the navigation filter below (the monitor's
  // own λ covers the gap).
  std::string resumed;
  if (mode_ == IntegrityMode::kMonitor && paused_since_ns_) resumed = Resume(nav, fix.t_ns);
  // A fix after a gap (an outage, or a rejection period): the navigation filter has been on
  // vision alone since its last fused fix, and its covariance gets the monitor's calibrated
  // inflation λ(gap) before it is compared with the fix (raised, not compounded, at each fix of
  // the gap), so that it covers the drift the fix would correct.
  const bool after_gap = mode_ == IntegrityMode::kMonitor && last_fused_ns_ &&
                         ToSeconds(fix.t_ns - *last_fused_ns_) >= options_.ramp_after_gap_s;
  if (after_gap) {
    // Dead reckoning since the last absolute fix: GPS, or a map fix navigation accepted.
    TimeNs since = *last_fused_ns_;
    if (last_map_nav_ns_) since = std::max(since, *last_map_nav_ns_);
    const double target = options_.VioInflation(ToSeconds(fix.t_ns - since));
    if (target > nav_inflation_) {
      nav.InflatePositionVelocity(target / nav_inflation_);
      nav_inflation_ = target;
    }
  }
  const Innovation aided = AidedInnovation(fix, nav);
  IntegrityRecord r;
  if (mode_ == IntegrityMode::kBaseline) {
    r = baseline_->Check(fix, aided);
  } else {
    if (!vio_) {
      Seed(nav, fix.t_ns);
      t3_settle_from_ns_ = fix.t_ns;  // the filter is still converging from its initial errors
    }
    vio_->PropagateTo(fix.t_ns);
    MonitorInputs in;
    const NominalState& x = vio_->state();
    const Vector3d& l = vio_->options().gps.lever_arm_B;
    const Matrix36d J = AntennaJacobian(x.q_BN, l);
    const MatrixXd P_core = vio_->CoreCovariance();
    in.p_N = AntennaPosition(x.p_NB, x.q_BN, l);
    in.P_pp = J * PoseBlock(P_core, I::kP, I::kTheta, I::kP, I::kTheta) * J.transpose();
    in.window = Window(fix.t_ns);
    // The monitor has run on vision alone since its seed: its covariance, too small over long
    // stretches, is inflated by the calibrated λ(τ) (integrity_options.h).
    const double lambda = MonitorInflation(fix.t_ns);
    in.P_pp *= lambda;
    if (in.window) {
      in.window->P_km_km *= lambda;
      in.window->P_k_km *= lambda;
    }
    const bool window_due = in.window.has_value();
    // T3 is the CUSUM of navigation's innovations, white only for a filter that fused the fix
    // before: after a refused fix (suspect, rejected) the innovation holds the drift of
    // navigation's coasting, not a pull of fused fixes, and summing it reads that drift as a
    // drag-off (drone path lifted 150 m: a suspect monitor's 2 s of refusals declared spoofing).
    const bool previous_fused = last_fix_ns_ && last_fused_ns_ && *last_fused_ns_ == *last_fix_ns_;
    const bool t3_held =
        after_gap || !previous_fused ||
        (t3_settle_from_ns_ && ToSeconds(fix.t_ns - *t3_settle_from_ns_) < options_.t3_settle_s);
    const bool gps_trusted = monitor_->state() != IntegrityState::kRejected;
    r = monitor_->Check(fix, in, t3_held ? std::nullopt : std::optional<Innovation>(aided));
    if (!IsInvalid(r)) {
      // The per-fix gate on the navigation filter's innovation: the fallback decision, and the
      // reference the monitor's health is judged against.
      const std::optional<Nis> nav_nis = ProjectedNis(aided.nu, aided.S, E_);
      const bool nav_consistent = nav_nis && nav_nis->T <= monitor_->t1_gate();
      if (last_fix_ns_ && health_ == MonitorHealth::kDegraded) {
        monitor_degraded_s_ += ToSeconds(fix.t_ns - *last_fix_ns_);
      }
      last_fix_ns_ = fix.t_ns;
      Innovation mon;
      mon.nu = fix.p_N - in.p_N;
      mon.S = in.P_pp + fix.R_p;
      UpdateHealth(nav, r, mon,
                   nav_nis ? std::optional<double>(nav_nis->T) : std::optional<double>(),
                   gps_trusted, nav_consistent);
      // A monitor that jumps: a declaration on a fix that agrees with the navigation filter,
      // one fix after the monitor itself agreed with GPS. No drag-off moves that fast (a ramp
      // crosses the band between the T1 gate and the declaration over several fixes, and a jump
      // of the fixes moves them off the navigation filter too): the monitor's state has moved.
      // Only a declaration by T1 itself (above its threshold, not merely its gate): one by T2 or
      // T3 (the CUSUM on navigation's own innovations catches a drag-off while T1 still passes
      // or sits in its suspect band) says nothing about the monitor's state, and taking it for a
      // jump let 1 m/s ramps through (seeds 103 and 105).
      const bool t1_declares = std::isfinite(r.t1) && r.t1 > monitor_->t1_threshold();
      if (health_ == MonitorHealth::kHealthy && r.event == IntegrityEvent::kSpoofing &&
          t1_declares && nav_consistent && previous_t1_passed_) {
        Degrade(nav, fix.t_ns,
                "monitor jumped: T1 " + std::to_string(r.t1).substr(0, 7) +
                    " one fix after a pass while GPS agrees with navigation");
      }
      previous_t1_passed_ = std::isfinite(r.t1) && r.t1 <= monitor_->t1_gate();
      // A declaration T1 did not share (T2 or T3 declared a drag-off while the monitor agreed
      // with the fix): the monitor agreed with the fixes it now refuses, so its passes are no
      // evidence that GPS is genuine again, and K of them re-admitted a 1 m/s tracking attack
      // that went on dragging navigation (straight_level, tuning seed 6: 50 m). Re-admission
      // then waits for the fixes to agree with navigation, on vision alone since the
      // declaration, for readmit_window_s (below), as after a monitor that disagrees.
      if (health_ == MonitorHealth::kHealthy && r.event == IntegrityEvent::kSpoofing) {
        t1_blind_alarm_ = std::isfinite(r.t1) && r.t1 <= monitor_->t1_gate();
      }
      if (health_ == MonitorHealth::kHealthy && t1_blind_alarm_ &&
          !options_.readmit_blind_alarm_by_passes && r.event == IntegrityEvent::kReadmitted) {
        monitor_->HoldRejected();
        r.event = IntegrityEvent::kRejected;
        r.fuse = false;
        r.state = IntegrityState::kRejected;
        r.reason = "rejected: " + r.reason +
                   ", held (spoofing was declared while T1 passed: navigation must agree first)";
      }
      if (health_ != MonitorHealth::kHealthy) {
        // An unproven or degraded monitor neither declares nor refuses: what it decided is
        // dropped with its statistics, and the navigation filter's own per-fix χ² gate
        // (estimator.gps.gate_probability) decides, as without a monitor.
        if (monitor_->state() != IntegrityState::kTrusted) monitor_->Reset();
        r.event = IntegrityEvent::kMonitorDegraded;
        r.fuse = true;
        r.state = IntegrityState::kTrusted;
        r.reason = std::string("monitor ") + ToString(health_) +
                   (health_note_.empty() ? "" : " (" + health_note_ + ")") +
                   ": to the navigation filter's gate" +
                   (nav_consistent ? "" : " (outside the T1 gate)") +
                   " [monitor said: " + r.reason + "]";
        nav_consistent_since_ns_.reset();
      } else if (monitor_->state() == IntegrityState::kRejected &&
                 r.event != IntegrityEvent::kSpoofing) {
        // No irreversible verdict: GPS that agrees with the navigation filter for long enough
        // while the monitor still disagrees means the monitor is what is wrong.
        if (!nav_consistent) {
          nav_consistent_since_ns_.reset();
        } else if (!nav_consistent_since_ns_) {
          nav_consistent_since_ns_ = fix.t_ns;
        }
        if (nav_consistent_since_ns_ &&
            ToSeconds(fix.t_ns - *nav_consistent_since_ns_) >= options_.readmit_window_s) {
          const double streak_s = ToSeconds(fix.t_ns - *nav_consistent_since_ns_);
          Degrade(nav, fix.t_ns,
                  "disagreed with GPS and navigation for " + std::to_string(streak_s).substr(0, 5) +
                      " s");
          nav_consistent_since_ns_.reset();
          t1_blind_alarm_ = false;
          r.event = IntegrityEvent::kReadmitted;
          r.fuse = true;
          r.state = IntegrityState::kTrusted;
          r.reason = "re-admitted: consistent with navigation for " +
                     std::to_string(streak_s).substr(0, 5) + " s; monitor degraded and re-seeded";
        }
      } else {
        nav_consistent_since_ns_.reset();
      }
      if (!resumed.empty()) r.reason = resumed + "; " + r.reason;
      CheckJamming(fix, r);
      if (!r.fuse || r.state != IntegrityState::kTrusted) passed_since_seed_ = false;
      if (window_due || !clone_t_ns_) {
        const bool warmup = ToSeconds(fix.t_ns - seed_times_.front()) < options_.reseed_warmup_s;
        const bool due = ToSeconds(fix.t_ns - *last_seed_ns_) >= options_.reseed_period_s;
        // Not while the navigation filter is still converging onto re-admitted GPS (a fix after
        // a gap starts the R_g ramp below): the monitor would inherit its drift as if it were
        // known, with λ restarted at 1.
        const bool converging =
            ramp_index_ < options_.ramp_fixes ||
            (last_fused_ns_ && ToSeconds(fix.t_ns - *last_fused_ns_) >= options_.ramp_after_gap_s);
        const bool reseed = options_.reseed_period_s > 0.0 && passed_since_seed_ && r.fuse &&
                            !converging && (warmup || due);
        if (reseed) Seed(nav, fix.t_ns);
        TakeClone(fix.t_ns);
      }
      if (options_.restore_on_alarm && r.event == IntegrityEvent::kSpoofing) {
        RestoreIfDragged(nav, r);
      }
    }
  }
  records_.push_back(r);
  if (!r.fuse) {
    RecordRejected(fix, aided, r.reason);
    return false;
  }
  fused_innovations_.push_back(aided);
  while (static_cast<int>(fused_innovations_.size()) > options_.restore_evidence_fixes) {
    fused_innovations_.pop_front();
  }
  // math.md §7.1 re-acquisition: after a gap, R_g starts inflated and decays over a few fixes.
  if (mode_ == IntegrityMode::kMonitor && last_fused_ns_ &&
      ToSeconds(fix.t_ns - *last_fused_ns_) >= options_.ramp_after_gap_s) {
    ramp_index_ = 0;
    t3_settle_from_ns_ = fix.t_ns;
  }
  last_fused_ns_ = fix.t_ns;
  nav_inflation_ = 1.0;
  if (ramp_index_ >= options_.ramp_fixes) return true;
  const double factor = std::pow(options_.ramp_initial_factor,
                                 1.0 - static_cast<double>(ramp_index_) / options_.ramp_fixes);
  ++ramp_index_;
  GpsFix ramped = fix;
  ramped.R_p *= factor;
  ramped.R_v *= factor;
  for (UpdateReport& rep : nav.UpdateGps(ramped)) {
    if (rep.accepted && rep.kind == MeasurementKind::kGpsPosition) fused_itself_ = true;
    reports_.push_back(std::move(rep));
  }
  records_.back().reason += "; fused with R_g x " + std::to_string(factor).substr(0, 6);
  return false;
}

void IntegrityGate::Finish(RunRecord& record) {
  record.integrity = records_;
  if (!reports_.empty()) {
    // By time; at equal times the runner's reports first (stable).
    record.updates.insert(record.updates.end(), reports_.begin(), reports_.end());
    std::stable_sort(record.updates.begin(), record.updates.end(),
                     [](const UpdateReport& a, const UpdateReport& b) { return a.t_ns < b.t_ns; });
    // The counts and NIS of the GPS reports changed; the rest is recomputed identically.
    record.metrics = ComputeMetrics(data_.truth, record.estimate, record.updates, data_.g_N,
                                    record.metrics.gps_loss_t_s);
  }
  ComputeIntegrityMetrics(records_, data_.gps, data_.gps_attacked, record.errors, record.metrics);
  record.metrics.monitor_degraded_s = monitor_degraded_s_;
  record.metrics.integrity_restores = static_cast<int>(restore_times_.size());
}

}  // namespace vigil
