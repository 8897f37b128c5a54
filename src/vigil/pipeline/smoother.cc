#include "vigil/pipeline/smoother.h"

#include "vigil/core/validate.h"

namespace vigil {

void BackendOptions::Validate(const std::string& where) const {
  RequireInRange(keyframe_every, 1, 199, where, "keyframe_every");
  RequireInRange(window_keyframes, 2, 100000, where, "window_keyframes");
  RequireInRange(loss_scale, 0.0, 1e6, where, "loss_scale");
  RequireInRange(max_iterations, 1, 1000, where, "max_iterations");
  RequireInRange(max_correction_mps, 1e-3, 1e6, where, "max_correction_mps");
  RequireInRange(reset_threshold_m, 0.0, 1e9, where, "reset_threshold_m");
  RequireDuration(outage_min_s, where, "outage_min_s");
}

}  // namespace vigil
