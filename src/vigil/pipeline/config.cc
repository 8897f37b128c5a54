#include "vigil/pipeline/config.h"

#include "vigil/core/validate.h"
#include "vigil/eval/outage_metrics.h"

namespace vigil {

void RunOptions::Validate(const std::string& where) const {
  RequireNonNegative(estimate_rate_hz, where, "estimate_rate_hz");
  RequireNonNegative(duration_s, where, "duration_s");
  ParseGpsOutages(gps_outages, where + ".gps_outages");  // throws naming the key
}

void Config::Validate() const {
  sim.Validate("sim");
  estimator.Validate("estimator");
  run.Validate("run");
  integrity.Validate("integrity");
  images.Validate("images");
  dataset.Validate("dataset");
}

}  // namespace vigil
