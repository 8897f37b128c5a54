#include "vigil/pipeline/config.h"

#include "vigil/core/validate.h"

namespace vigil {

void RunOptions::Validate(const std::string& where) const {
  RequireNonNegative(estimate_rate_hz, where, "estimate_rate_hz");
  RequireNonNegative(duration_s, where, "duration_s");
}

void Config::Validate() const {
  sim.Validate("sim");
  estimator.Validate("estimator");
  run.Validate("run");
  integrity.Validate("integrity");
  images.Validate("images");
}

}  // namespace vigil
