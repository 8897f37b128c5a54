#include "vigil/pipeline/smoother.h"

#include <algorithm>

#include "vigil/core/validate.h"

namespace vigil {

void BackendOptions::Validate(const std::string& where) const {
  RequireInRange(keyframe_every, 1, 199, where, "keyframe_every");
  RequireInRange(window_keyframes, 2, 100000, where, "window_keyframes");
  RequireInRange(loss_scale, 0.0, 1e6, where, "loss_scale");
  RequireInRange(max_iterations, 1, 1000, where, "max_iterations");
  RequireInRange(solve_every_keyframes, 1, 1000, where, "solve_every_keyframes");
  RequireInRange(max_correction_mps, 1e-3, 1e6, where, "max_correction_mps");
  RequireInRange(reset_threshold_m, 0.0, 1e9, where, "reset_threshold_m");
  RequireDuration(outage_min_s, where, "outage_min_s");
}

LiveOutput LiveOutputShaper::Next(const EstimateSample& e) {
  if (live_ && e.t_ns <= live_->t_ns) return *live_;  // re-emitted at the end
  // The target is the filter's own pose: the filter fuses every fix a back end holds, so its
  // present is at least as well anchored as the back end's newest node, which lags it by a
  // window of clones. A back end's work is the past; the live output only never jumps.
  LiveOutput o;
  o.t_ns = e.t_ns;
  o.q_BN = e.q_BN;
  o.v_N = e.v_N;
  if (!live_) {
    o.p_NB = e.p_NB;
  } else {
    const double dt = ToSeconds(e.t_ns - live_->t_ns);
    const Eigen::Vector3d v = 0.5 * (e.v_N + live_->v_N);
    const Eigen::Vector3d predicted = live_->p_NB + v * dt;
    const Eigen::Vector3d to_go = e.p_NB - predicted;
    const double step_max = max_correction_mps_ * dt;
    o.reset_counter = live_->reset_counter;
    if (to_go.norm() > reset_threshold_m_ && !correcting_) {
      ++o.reset_counter;  // a correction starts
      correcting_ = true;
    }
    if (to_go.norm() <= step_max) {
      o.p_NB = e.p_NB;
      correcting_ = false;
    } else {
      o.p_NB = predicted + to_go * (step_max / to_go.norm());
    }
    o.correction_left_m = (e.p_NB - o.p_NB).norm();
    live_step_max_m_ = std::max(live_step_max_m_, (o.p_NB - predicted).norm());
    if (last_filter_) {
      const Eigen::Vector3d filter_predicted =
          last_filter_->p_NB + 0.5 * (e.v_N + last_filter_->v_N) * dt;
      filter_step_max_m_ = std::max(filter_step_max_m_, (e.p_NB - filter_predicted).norm());
    }
  }
  last_filter_ = e;
  live_ = o;
  return o;
}

}  // namespace vigil
