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
}

}  // namespace vigil
