// The fault models of scenarios.md §5 applied to a genuine fix stream (see gps_faults.h).
#include "vigil/sim/gps_faults.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

// Truth position at t_ns, linearly interpolated between the bracketing samples.
std::optional<Eigen::Vector3d> TruthPositionAt(const std::vector<TruthSample>& truth, TimeNs t_ns) {
  if (truth.empty() || t_ns < truth.front().t_ns || t_ns > truth.back().t_ns) return std::nullopt;
  const auto after = std::lower_bound(truth.begin(), truth.end(), t_ns,
                                      [](const TruthSample& s, TimeNs t) { return s.t_ns < t; });
  if (after->t_ns == t_ns) return after->p_NB;
  const TruthSample& b = *after;
  const TruthSample& a = *(after - 1);
  const double w = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return ((1.0 - w) * a.p_NB + w * b.p_NB).eval();
}

// A sample of N(0, R) drawn from `rng`.
Eigen::Vector3d DrawNoise(const Eigen::Matrix3d& R, Rng& rng) {
  const Eigen::LLT<Eigen::Matrix3d> llt(R);
  VIGIL_CHECK(llt.info() == Eigen::Success, "a simulated fix covariance must be positive definite");
  return llt.matrixL() * rng.NormalVector<3>();
}

}  // namespace

void GpsAttackOptions::Validate(const std::string& where) const {
  RequireDuration(start_s, where, "start_s");
  RequireDuration(duration_s, where, "duration_s");
  RequireNonNegative(magnitude_m, where, "magnitude_m");
  RequireNonNegative(rate_mps, where, "rate_mps");
  RequireFinite(direction_deg, where, "direction_deg");
  RequirePositiveDuration(delay_s, where, "delay_s");
  RequireDuration(capture_s, where, "capture_s");
  RequirePositiveDuration(jamming_growth_s, where, "jamming_growth_s");
  if (!std::isfinite(jamming_noise_factor) || jamming_noise_factor < 1.0) {
    std::ostringstream os;
    os << FieldName(where, "jamming_noise_factor") << ": must be finite and >= 1, got "
       << jamming_noise_factor;
    throw InputError(os.str());
  }
}

void GpsOutageOptions::Validate(const std::string& where) const {
  RequireDuration(start_s, where, "start_s");
  RequireDuration(end_s, where, "end_s");
  if (end_s < start_s) {
    std::ostringstream os;
    os << FieldName(where, "end_s") << ": must not be before start_s = " << start_s << ", got "
       << end_s;
    throw InputError(os.str());
  }
}

Eigen::Vector3d HorizontalDirection(double azimuth_deg, const Eigen::Vector3d& g_N) {
  VIGIL_CHECK(g_N.norm() > 0.0, "gravity must not be zero");
  const Eigen::Vector3d down = g_N.normalized();
  Eigen::Vector3d north = Eigen::Vector3d::UnitX() - down.x() * down;
  if (north.norm() < 1e-9) north = Eigen::Vector3d::UnitY() - down.y() * down;
  north.normalize();
  const Eigen::Vector3d east = down.cross(north);
  const double a = azimuth_deg * kPi / 180.0;
  return std::cos(a) * north + std::sin(a) * east;
}

GpsFaultStream::GpsFaultStream(const GpsAttackOptions& attack, const GpsOutageOptions& outage,
                               const Eigen::Vector3d& g_N, std::uint64_t seed)
    : attack_(attack), outage_(outage), noise_rng_(0) {
  attack.Validate("attack");
  outage.Validate("outage");
  Rng root(seed);
  Rng direction_rng = root.Fork();
  noise_rng_ = root.Fork();
  const double azimuth_deg =
      attack.random_direction ? direction_rng.Uniform(0.0, 360.0) : attack.direction_deg;
  u_ = HorizontalDirection(azimuth_deg, g_N);
  const bool directional = attack.type == GpsAttackType::kJump ||
                           attack.type == GpsAttackType::kRamp ||
                           attack.type == GpsAttackType::kTracking;
  offset_direction_N_ = directional ? u_ : Eigen::Vector3d::Zero();
}

std::optional<GpsFix> GpsFaultStream::Apply(const GpsFix& g,
                                            const std::optional<Eigen::Vector3d>& p_true,
                                            bool* attacked) {
  const GpsAttackOptions& attack = attack_;
  const TimeNs t0_ns = FromSeconds(attack.start_s);
  const TimeNs t1_ns = attack.duration_s > 0.0 ? FromSeconds(attack.start_s + attack.duration_s)
                                               : std::numeric_limits<TimeNs>::max();
  const bool in_attack = attack.type != GpsAttackType::kNone && g.t_ns >= t0_ns && g.t_ns < t1_ns;
  const bool in_outage =
      g.t_ns >= FromSeconds(outage_.start_s) && g.t_ns < FromSeconds(outage_.end_s);
  if (attack.type == GpsAttackType::kMeaconing) {
    // Keep the latest genuine fix at or before t - delay and the ones after it.
    history_.push_back(g);
    const TimeNs replay_ns = g.t_ns - FromSeconds(attack.delay_s);
    while (history_.size() > 1 && history_[1].t_ns <= replay_ns) history_.pop_front();
  }
  const double since_s = ToSeconds(g.t_ns - t0_ns);  // t - t0, meaningful inside the attack
  GpsFix fix = g;
  bool reported = true;
  if (in_attack) {
    if (attack.type == GpsAttackType::kJump) {
      fix.p_N = g.p_N + attack.magnitude_m * u_;
    } else if (attack.type == GpsAttackType::kRamp) {
      fix.p_N = g.p_N + attack.rate_mps * since_s * u_;
    } else if (attack.type == GpsAttackType::kFreeze) {
      if (!frozen_p_N_) frozen_p_N_ = g.p_N;
      fix.p_N = *frozen_p_N_;
    } else if (attack.type == GpsAttackType::kMeaconing) {
      // Replay: the latest genuine fix recorded at or before t - delay.
      const TimeNs replay_ns = g.t_ns - FromSeconds(attack.delay_s);
      if (history_.front().t_ns > replay_ns) {
        reported = false;
      } else {
        fix = history_.front();
        fix.t_ns = g.t_ns;
      }
    } else if (attack.type == GpsAttackType::kTracking) {
      if (!p_true) {
        throw InputError("attack.type: tracking needs the truth at every fix time (fix at " +
                         std::to_string(g.t_ns) + " ns is outside the truth)");
      }
      fix.p_N = *p_true + DrawNoise(g.R_p, noise_rng_);
      const double drag_s = since_s - attack.capture_s;
      if (drag_s > 0.0) fix.p_N += attack.rate_mps * drag_s * u_;
    } else if (attack.type == GpsAttackType::kJamming) {
      if (since_s >= attack.jamming_growth_s) {
        reported = false;
      } else {
        const double s =
            1.0 + (attack.jamming_noise_factor - 1.0) * since_s / attack.jamming_growth_s;
        fix.p_N = g.p_N + std::sqrt(s * s - 1.0) * DrawNoise(g.R_p, noise_rng_);
        fix.R_p = s * s * g.R_p;
        if (fix.v_N) {
          fix.v_N = *g.v_N + std::sqrt(s * s - 1.0) * DrawNoise(g.R_v, noise_rng_);
          fix.R_v = s * s * g.R_v;
        }
      }
    }
  }
  *attacked = in_attack;
  if (!reported || in_outage) return std::nullopt;
  return fix;
}

GpsFaultResult ApplyGpsFaults(const std::vector<GpsFix>& genuine,
                              const std::vector<TruthSample>& truth, const GpsAttackOptions& attack,
                              const GpsOutageOptions& outage, const Eigen::Vector3d& g_N,
                              std::uint64_t seed) {
  GpsFaultStream stream(attack, outage, g_N, seed);
  GpsFaultResult out;
  out.offset_direction_N = stream.offset_direction_N();
  out.gps.reserve(genuine.size());
  out.attacked.reserve(genuine.size());
  for (const GpsFix& g : genuine) {
    std::optional<Eigen::Vector3d> p_true;
    if (attack.type == GpsAttackType::kTracking) p_true = TruthPositionAt(truth, g.t_ns);
    bool attacked = false;
    const std::optional<GpsFix> fix = stream.Apply(g, p_true, &attacked);
    if (!fix) continue;
    out.gps.push_back(*fix);
    out.attacked.push_back(attacked);
  }
  return out;
}

}  // namespace vigil
