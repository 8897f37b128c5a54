// A back end behind the navigator (issue 14, docs/backend.md). RunStream hands it the
// navigator's keyframe chain (navigator/keyframes.h), the fixes the filter fused tied to it, and
// the written estimates; it gives back the smoothed trajectory, written when its keyframes are
// final (late: they leave the back end's window, or the run ends), and the live output moved to
// the corrected solution at a bounded rate. The Ceres pose graph that implements it is
// backend/backend.h, a library of its own; RunStream takes it as this interface, as it takes the
// map-fix source.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vigil/core/enum_names.h"
#include "vigil/core/time.h"
#include "vigil/estimator/estimate.h"
#include "vigil/navigator/keyframes.h"
#include "vigil/navigator/navigator.h"

namespace vigil {

/// Whether a run has the back end (BackendOptions::mode).
enum class BackendMode { kAuto, kOn, kOff };
constexpr std::array<EnumName<BackendMode>, 3> EnumNames(BackendMode) {
  return {{{BackendMode::kAuto, "auto"}, {BackendMode::kOn, "on"}, {BackendMode::kOff, "off"}}};
}

/// Where the back end runs (BackendOptions::thread).
enum class BackendThread { kAuto, kOn, kOff };
constexpr std::array<EnumName<BackendThread>, 3> EnumNames(BackendThread) {
  return {
      {{BackendThread::kAuto, "auto"}, {BackendThread::kOn, "on"}, {BackendThread::kOff, "off"}}};
}

struct BackendOptions {
  /// auto: on when the run fuses GPS or map fixes with the MSCKF visual update (the keyframes
  /// are its clones); on: the same, and a run that cannot have it says why in its metrics; off.
  BackendMode mode = BackendMode::kAuto;
  /// A back-end keyframe every this many MSCKF clones (< estimator.max_clones: both ends of a
  /// link are in the filter at once). 8 × visual.keyframe_distance_m 12.5 m = 100 m.
  int keyframe_every = 8;
  /// Keyframes in the pose graph before the oldest is marginalised into a prior: the longest
  /// stretch of the past a returning fix can still correct (300 × 100 m = 30 km).
  int window_keyframes = 300;
  /// Cauchy loss on the fixes, in σ of the whitened residual (0: plain least squares).
  double loss_scale = 3.0;
  /// The nodes carry velocity and biases and are linked by the IMU preintegrated between them
  /// as well as by the filter's relative pose (docs/backend.md). Off by default: on the tuning
  /// seeds 1-5 of reacquisition_600s it moved the outage RMS by 1 % (17.51 against 17.67 m) for
  /// ten times the solve time.
  bool imu_factors = false;
  int max_iterations = 20;  ///< Levenberg–Marquardt iterations per solve
  /// While the fixes are continuous (every node since the last solve has one), a solve every
  /// this many keyframes; a fix at a node after one without any (an outage's end) is solved at
  /// once. The written trajectory is final only when a node leaves the window (300 keyframes
  /// later) or at the end, where a solve always runs; a solve per keyframe (1) spent the second
  /// core's time, and with it 2-3 % of the front end's, on re-solving a graph that fixes every
  /// 100 m had hardly moved (docs/backend.md, "Running it").
  int solve_every_keyframes = 10;
  /// on: the back end runs on a thread of its own (AsyncSmoother), so that no IMU-rate output
  /// waits for a solve (18 ms every 4 s of flight with GPS; 108 ms p99 with imu_factors); off: as
  /// an explicit step after each IMU sample, in the caller's thread; auto: on in `vigil live`,
  /// and in `vigil run` and Python's run on a machine with two cores or more (an offline 600 s
  /// flight with GPS throughout takes 18 % less time: the solves take the second core), a step
  /// otherwise. The written trajectory is the same either way.
  BackendThread thread = BackendThread::kAuto;
  /// The live output moves to the corrected solution (a filter that jumps at a returning fix, a
  /// back end that re-anchors) at most this fast, m/s.
  double max_correction_mps = 5.0;
  /// A correction larger than this counts as a reset (LiveOutput::reset_counter), m: above
  /// the filter's own visual updates through a long outage (up to about 1 m on the tuning seeds
  /// 1-10 of reacquisition_600s), below a returning GPS's pull (tens of metres).
  double reset_threshold_m = 5.0;
  /// A gap between the fixes fused longer than this is an outage in the metrics
  /// (backend_ate_outage_m, filter_ate_outage_m), s.
  double outage_min_s = 2.0;

  template <class V>
  void Visit(V& v) {
    v("mode", mode, "auto (on with GPS or map fixes and the MSCKF) | on | off");
    v("keyframe_every", keyframe_every,
      "a back-end keyframe every this many MSCKF clones (< estimator.max_clones)");
    v("window_keyframes", window_keyframes,
      "keyframes in the pose graph before the oldest is marginalised into a prior");
    v("loss_scale", loss_scale, "Cauchy loss scale on fixes, σ; 0 = least squares");
    v("imu_factors", imu_factors,
      "nodes with velocity and biases, linked by preintegrated IMU too; false: poses only");
    v("max_iterations", max_iterations, "Levenberg-Marquardt iterations per solve");
    v("solve_every_keyframes", solve_every_keyframes,
      "while fixes are continuous, a solve every this many keyframes (a fix after an outage: at "
      "once); 1 = every keyframe");
    v("thread", thread,
      "auto (on in vigil live, and in vigil run with two cores or more) | on: the back end on a "
      "thread of its own | off: a step in the run loop");
    v("max_correction_mps", max_correction_mps,
      "the live output moves to a corrected solution at most this fast, m/s");
    v("reset_threshold_m", reset_threshold_m,
      "a live-output correction larger than this counts as a reset, m");
    v("outage_min_s", outage_min_s, "gap between fused fixes counted as an outage (metrics), s");
  }
  void Validate(const std::string& where) const;
};

/// What a live consumer (an autopilot) is given at a navigator output: continuous in position,
/// moving to the corrected solution at most max_correction_mps, with a count of the corrections
/// larger than reset_threshold_m (MAVLink ODOMETRY reset_counter, modulo 256).
struct LiveOutput {
  TimeNs t_ns = 0;
  Eigen::Vector3d p_NB = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_BN = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_N = Eigen::Vector3d::Zero();
  std::uint32_t reset_counter = 0;
  /// Distance to the corrected solution still to go, m.
  double correction_left_m = 0.0;
};

/// The live output's shaping: the filter's own pose, approached at most max_correction_mps after
/// it jumps (a returning fix, a re-anchoring), a reset counted when a correction larger than
/// reset_threshold_m starts. A function of the filter's outputs alone, so that it runs where the
/// outputs are made while a back end solves elsewhere (AsyncSmoother).
class LiveOutputShaper {
 public:
  LiveOutputShaper(double max_correction_mps, double reset_threshold_m)
      : max_correction_mps_(max_correction_mps), reset_threshold_m_(reset_threshold_m) {}
  /// The live output at the filter's estimate `e` (every output, in time order; an estimate not
  /// later than the last one gives the last output again).
  LiveOutput Next(const EstimateSample& e);
  std::uint32_t resets() const { return live_ ? live_->reset_counter : 0; }
  double live_step_max_m() const { return live_step_max_m_; }      ///< largest jump of the output
  double filter_step_max_m() const { return filter_step_max_m_; }  ///< ... of the filter's

 private:
  double max_correction_mps_, reset_threshold_m_;
  std::optional<LiveOutput> live_;
  std::optional<EstimateSample> last_filter_;
  bool correcting_ = false;
  double live_step_max_m_ = 0.0, filter_step_max_m_ = 0.0;
};

struct SmootherStats {
  std::int64_t keyframes = 0;       ///< nodes that entered the pose graph
  std::int64_t chains = 0;          ///< chains started (KeyframeStart)
  std::int64_t fixes = 0;           ///< fixes given to the pose graph
  std::int64_t fixes_orphaned = 0;  ///< fixes whose keyframe never entered (a broken chain)
  std::int64_t solves = 0;
  double solve_ms_mean = 0.0;  ///< per solve (at most one per new keyframe)
  double solve_ms_p99 = 0.0;
  double solve_ms_max = 0.0;
  double ms_total = 0.0;       ///< all the graph's work: links, fixes, solves, marginalisation
  int window_max = 0;          ///< most nodes held at once
  std::int64_t imu_links = 0;  ///< links with an IMU factor (backend.imu_factors)
  std::int64_t imu_links_missing = 0;  ///< links whose IMU samples did not cover them
  std::size_t held_max = 0;            ///< most written samples held at once
  std::size_t imu_held_max = 0;        ///< most IMU samples held at once
  std::int64_t resets = 0;             ///< LiveOutput::reset_counter at the end
  double live_step_max_m = 0.0;        ///< largest jump of the live output
  double filter_step_max_m = 0.0;      ///< largest jump of the filter's own output
};

class TrajectorySmoother : public KeyframeSink {
 public:
  /// A written estimate (RunStream's thinned output) and the keyframe it is relative to (none
  /// before the chain's first keyframe).
  virtual void AddEstimate(const EstimateSample& estimate,
                           const std::optional<KeyframePose>& keyframe) = 0;
  /// The work due: a solve after new keyframes, marginalisation beyond the window. An explicit
  /// step: the caller runs it where it can wait (never inside the IMU-rate output path).
  virtual void Step() = 0;
  /// End of data: the last solve; everything becomes final.
  virtual void Finish() = 0;
  /// Appends the written samples that became final since the last call, in time order.
  virtual void TakeWritten(std::vector<PoseSample>* out) = 0;
  /// The live output at navigator output `out` (every output, in time order).
  virtual LiveOutput Live(const NavOutput& out) = 0;
  virtual SmootherStats stats() const = 0;
};

}  // namespace vigil
