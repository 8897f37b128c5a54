// The ESKF that sequences propagation, updates, injection and reset (math.md §3, §6.4, §7.1).
// It owns the nominal state, a sliding window of pose clones, the SLAM landmarks kept in the
// state, and the joint covariance
//   P = [P_II P_IC; P_CI P_CC]   (I: the 15 core errors, C: 6 per clone, then 3 per landmark,
//   then the auxiliary states of the air data and magnetometer, state.h AuxKind).
// P_II is propagated at every IMU sample; the cross terms P_IC are not: the step transitions are
// accumulated into Φ_acc and applied once (P_IC ← Φ_acc P_IC) before anything reads or changes
// the clone part, i.e. once per camera frame (math.md §6.4 "Propagation"). Landmarks, like
// clones, are constant under propagation.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "vigil/estimator/estimate.h"
#include "vigil/estimator/options.h"
#include "vigil/estimator/propagation.h"
#include "vigil/estimator/state.h"
#include "vigil/estimator/update.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// The estimate of nominal state x with core covariance P (velocity error in `frame`).
EstimateSample MakeEstimateSample(const NominalState& x, const Matrix15d& P,
                                  VelocityErrorFrame frame);

class Estimator {
 public:
  /// Starts at x0 with P0 from options.initial. `imu_noise` is the filter's Q.
  Estimator(const EstimatorOptions& options, const ImuNoise& imu_noise, const NominalState& x0);
  /// Starts at x0 with the core covariance P0 (e.g. from an initialisation that correlates tilt
  /// and accelerometer bias). Throws InputError when P0 is not finite or not symmetric.
  Estimator(const EstimatorOptions& options, const ImuNoise& imu_noise, const NominalState& x0,
            const Matrix15d& P0);

  /// Integrates from the current state time to imu.t_ns with the mean of the previous and this
  /// sample (held constant over the step; the first sample only initialises the input).
  /// Samples at or before the state time only replace the held input.
  void Propagate(const ImuSample& imu);

  /// Integrates to t_ns with the last held IMU input (for measurements between IMU samples).
  void PropagateTo(TimeNs t_ns);

  /// GPS position (and, if enabled and present, velocity) update with the χ² gate
  /// (math.md 7.1). Invalid fixes (non-finite, non-positive-definite or absurd covariance, a
  /// time before the state) are rejected with a reason and never fused.
  std::vector<UpdateReport> UpdateGps(const GpsFix& fix);

  /// Generic update on the full error state (core, clones, landmarks): r = H δx + n,
  /// n ~ N(0, R).
  /// Injects and resets when accepted.
  UpdateReport Update(const Eigen::MatrixXd& H, const Eigen::VectorXd& r, const Eigen::MatrixXd& R,
                      double gate, MeasurementKind kind);
  /// The same for an H that is zero outside the columns `cols` (strictly increasing): `H_c`
  /// holds those columns only (see EkfUpdate).
  UpdateReport Update(const Eigen::MatrixXd& H_c, const std::vector<int>& cols,
                      const Eigen::VectorXd& r, const Eigen::MatrixXd& R, double gate,
                      MeasurementKind kind);
  /// The same for a measurement stacked from independent blocks, processed block after block
  /// (EkfUpdate over UpdateBlocks: the stacked update, at the blocks' cost).
  UpdateReport Update(const std::vector<UpdateBlock>& blocks, double gate, MeasurementKind kind);

  /// Barometer update (options().baro, docs/estimator.md "Air data"): the first sample adds the
  /// offset state b_h (fully unknown: it takes the sample's height difference) and reports an
  /// accepted update of dof 0. Out-of-range or non-finite samples are rejected with a reason.
  UpdateReport UpdateBaro(const BaroSample& baro);
  /// Airspeed update (options().airspeed): the true airspeed IAS·√(ρ₀/ρ), ρ from the standard
  /// atmosphere at `pressure_altitude_m` (NaN: sea level), against |v_N − w|. The first sample
  /// adds the wind states. Samples below airspeed.min_mps are rejected ("below the pitot's
  /// range"); so are absurd or non-finite ones.
  UpdateReport UpdateAirspeed(const AirspeedSample& airspeed, double pressure_altitude_m);
  /// Zero-sideslip pseudo-measurement at t_ns (options().airspeed.sideslip_sigma_deg): sin β of
  /// the air-relative velocity against the wind state (PredictSideslip) is 0. Needs the wind
  /// state (the first airspeed sample adds it): rejected with a reason without one, and when the
  /// air-relative speed is near zero. Whether to call it is the caller's (the navigator's).
  UpdateReport UpdateSideslip(TimeNs t_ns);
  /// Magnetometer update (options().mag): the first sample adds the hard-iron offset (prior) and
  /// the earth field (from the sample), then the declination pseudo-measurement when
  /// mag.declination_deg is known; later samples the 3-axis field update.
  std::vector<UpdateReport> UpdateMag(const MagSample& mag);

  /// Error-state index of auxiliary state `kind`, or -1 when it is not in the state.
  int AuxIndex(AuxKind kind) const;
  /// Its estimate, or null.
  const Eigen::VectorXd* Aux(AuxKind kind) const;
  /// Its marginal covariance (empty when absent).
  Eigen::MatrixXd AuxCovariance(AuxKind kind);
  const std::vector<AuxBlock>& aux() const { return aux_; }
  /// Adds auxiliary state `kind` (absent) with estimate `value`, covariance P_aa, uncorrelated
  /// with the rest, and random-walk density `walk` (a Gauss–Markov process when tau_s > 0,
  /// AuxBlock).
  void AddIndependentAux(AuxKind kind, const Eigen::VectorXd& value, const Eigen::MatrixXd& P_aa,
                         double walk, double tau_s = 0.0);
  int aux_size() const { return aux_size_; }
  /// Removes auxiliary state `kind` (if present) with its rows and columns: its model no longer
  /// holds (e.g. the magnetometer's axes were wrong) and it is to enter again from its sensor.
  void RemoveAux(AuxKind kind);
  /// Changes the process of auxiliary state `kind` from the next step on (AuxBlock::walk,
  /// tau_s), e.g. a correlation over distance turned into time at the current speed. Nothing
  /// when the state is absent.
  void SetAuxProcess(AuxKind kind, double walk, double tau_s);

  /// Appends a clone of the current pose (math.md §6.4 augmentation), after the other clones
  /// and before the landmarks.
  void AugmentClone();
  /// Removes clone j's rows and columns (marginalisation).
  void MarginalizeClone(int j);
  /// Moves clone j, with its rows and columns, to the back of the window; estimate and
  /// covariance are otherwise unchanged. Lets a caller keep a clone of its own behind the sliding
  /// window (e.g. the integrity monitor's T2 position clone, pipeline/integrity_gate.h), where
  /// MsckfUpdater, which marginalises from the front, never takes it.
  void MoveCloneToBack(int j);

  /// Raises the position and velocity variances to `factor` (>= 1, finite) times their values:
  /// adds (factor - 1) P_pp as a translation common to the current pose and every clone (the
  /// unobservable offset of a whole VIO trajectory) and (factor - 1) P_vv to the velocity, leaving
  /// their correlations with attitude and biases unchanged. For a caller that knows from Monte
  /// Carlo that the covariance has become too small, e.g. after a long stretch without GPS
  /// (pipeline/integrity_gate.h). Throws InputError for a factor < 1 or not finite.
  void InflatePositionVelocity(double factor);

  /// Adds landmark `id` at p_N, from a measurement r = H_x δx + H_f δf + n, n ~ N(0, R), with
  /// H_x over the current error state and H_f (3 × 3) invertible: δf = H_f⁻¹(r − H_x δx − n),
  /// so P_ff = H_f⁻¹(H_x P H_xᵀ + R)H_f⁻ᵀ and P_fx = −H_f⁻¹H_x P (the delayed initialisation of
  /// a feature triangulated from clones; it adds no information about δx). The estimate is
  /// p_N + H_f⁻¹ r. Throws InputError for a singular H_f, a repeated id or wrong sizes.
  void AugmentLandmark(std::uint64_t id, const Eigen::Vector3d& p_N, const Eigen::MatrixXd& H_x,
                       const Eigen::Matrix3d& H_f, const Eigen::Vector3d& r,
                       const Eigen::Matrix3d& R);
  /// Removes landmark k's rows and columns (marginalisation).
  void MarginalizeLandmark(int k);
  /// Index of landmark `id` in landmarks(), or -1.
  int FindLandmark(std::uint64_t id) const;

  const NominalState& state() const { return x_; }
  const std::deque<PoseClone>& clones() const { return clones_; }
  int num_clones() const { return static_cast<int>(clones_.size()); }
  const std::vector<StateLandmark>& landmarks() const { return landmarks_; }
  int num_landmarks() const { return static_cast<int>(landmarks_.size()); }
  /// Dimension of the error state: 15 + 6 clones + 3 landmarks + the auxiliary states.
  int ErrorSize() const { return ErrorIndex::Size(num_clones(), num_landmarks()) + aux_size_; }
  /// First error-state index of landmark k.
  int LandmarkIndex(int k) const { return ErrorIndex::Landmark(num_clones(), k); }
  const EstimatorOptions& options() const { return options_; }
  /// The IMU noise the filter's Q is made from.
  const ImuNoise& imu_noise() const { return imu_noise_; }
  /// Changes the clone window (options().max_clones); the clones beyond it leave at the next
  /// keyframe (MsckfUpdater). The integrity monitor runs a copy of this filter in a shorter one.
  /// Throws InputError outside [visual.min_clones_per_feature, 200].
  void SetMaxClones(int max_clones);
  /// Changes how later updates evaluate the covariance (EstimatorOptions::covariance_form).
  void SetCovarianceForm(CovarianceForm form) { options_.covariance_form = form; }

  /// Joint covariance (12 × 12) of clones j and k over [δp_j, δθ_j, δp_k, δθ_k] (propagation
  /// leaves the clone part alone, so it is always current).
  Eigen::Matrix<double, 12, 12> ClonePairCovariance(int j, int k) const;

  /// Core covariance P_II (always current).
  const Matrix15d& CoreCovariance() const { return P_II_; }
  /// Full covariance with the cross terms brought up to date.
  Eigen::MatrixXd Covariance();
  /// Applies the accumulated transition to P_IC now (P_IC ← Φ_acc P_IC). Called by everything
  /// that reads or changes the clone part; public so that a caller can choose when to pay it.
  void FlushCrossTerms();

  /// Estimate with marginal covariances, for outputs and metrics.
  EstimateSample Snapshot() const;
  /// The IMU sample whose input is held (the last one given to Propagate), if any.
  const std::optional<ImuSample>& last_imu() const { return last_imu_; }

 private:
  void Step(const ImuStepInput& u);
  void Inject(const Eigen::VectorXd& dx);
  /// Injects an accepted update's δx̂ into the state and applies the reset to the stored
  /// covariance (its blocks, symmetrised).
  void InjectAndReset(const Eigen::VectorXd& dx);
  void SetCovariance(const Eigen::MatrixXd& P);
  /// P(:, cols) (n × cols) from the stored blocks; the cross terms must be flushed.
  Eigen::MatrixXd CovarianceColumns(const std::vector<int>& cols) const;
  /// An accepted column update on the stored blocks, without assembling P: P ← P − L Rᵀ
  /// (EkfUpdateFactors), then InjectAndReset; symmetric as the dense update's.
  void ApplyInPlace(const CovarianceDecrement& d, const Eigen::VectorXd& dx);
  /// Keeps the columns `keep` (indices into the C part) of P_IC and the rows and columns `keep`
  /// of P_CC, in that order: removes or permutes clone and landmark blocks.
  void SelectAugmented(const std::vector<int>& keep);
  std::vector<UpdateReport> RejectFix(const GpsFix& fix, const std::string& reason) const;
  /// Appends auxiliary state `kind` with estimate `value`, cross covariance P_ax (k × n, over the
  /// current error state) and covariance P_aa.
  void AddAux(AuxKind kind, const Eigen::VectorXd& value, const Eigen::MatrixXd& P_ax,
              const Eigen::MatrixXd& P_aa, double walk, double tau_s = 0.0);

  EstimatorOptions options_;
  ImuNoise imu_noise_;
  NominalState x_;
  std::deque<PoseClone> clones_;
  std::vector<StateLandmark> landmarks_;
  std::vector<AuxBlock> aux_;  ///< after the landmarks, in the order they entered
  int aux_size_ = 0;
  double baro_ref_height_m_ = 0.0;  ///< h_ref of the baro scale error: u·p at its first sample
  double mag_norm_ = 1.0;  ///< |m| of the first magnetometer sample: the scale of its units
  Matrix15d P_II_;
  Eigen::MatrixXd P_IC_;  ///< 15 × (6N + 3L + A) cross terms, stale by phi_acc_ until flushed
  Eigen::MatrixXd P_CC_;  ///< clones and landmarks (unchanged by propagation)
  ErrorTransition phi_acc_ = ErrorTransition::Identity();
  bool phi_pending_ = false;
  std::optional<ImuSample> last_imu_;
};

}  // namespace vigil
