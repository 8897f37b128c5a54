#include "vigil/pipeline/config.h"

#include "vigil/core/error.h"
#include "vigil/core/validate.h"
#include "vigil/eval/outage_metrics.h"

namespace vigil {

void RunOptions::Validate(const std::string& where) const {
  RequireNonNegative(estimate_rate_hz, where, "estimate_rate_hz");
  RequireDuration(duration_s, where, "duration_s");
  ParseGpsOutages(gps_outages, where + ".gps_outages");  // throws naming the key
  if (init_source != RunInitSource::kTruth && (init_biases_from_truth || perturb_initial_state)) {
    throw InputError(where + ".init_biases_from_truth and " + where +
                     ".perturb_initial_state need " + where + ".init_source: truth");
  }
}

void Config::Validate() const {
  sim.Validate("sim");
  estimator.Validate("estimator");
  navigator.Validate("navigator");
  run.Validate("run");
  integrity.Validate("integrity");
  images.Validate("images");
  dataset.Validate("dataset");
  map.Validate("map");
  backend.Validate("backend");
  if (backend.mode == BackendMode::kOn && backend.keyframe_every >= estimator.max_clones) {
    throw InputError("backend.keyframe_every (" + std::to_string(backend.keyframe_every) +
                     ") must be below estimator.max_clones (" +
                     std::to_string(estimator.max_clones) +
                     "): both ends of a link must be in the filter at once");
  }
}

}  // namespace vigil
