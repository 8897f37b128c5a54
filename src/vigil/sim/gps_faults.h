// GPS faults and attacks of scenarios.md §5 (jump, ramp/drag-off, freeze, meaconing, tracking
// spoofer, jamming, outage), as a pure function of the genuine fix stream, the truth, the options
// and a seed. A spoofed fix keeps the receiver's stated covariance R_p (a spoofer does not announce
// itself); jamming inflates R_p as the receiver would. Every reported fix is labelled attacked or
// not, for evaluation only.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "vigil/core/enum_names.h"
#include "vigil/core/random.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// The simulated GPS attack (scenarios.md §4): none, or what transforms the genuine fixes.
enum class GpsAttackType { kNone, kJump, kRamp, kFreeze, kMeaconing, kTracking, kJamming };
constexpr std::array<EnumName<GpsAttackType>, 7> EnumNames(GpsAttackType) {
  return {{{GpsAttackType::kNone, "none"},
           {GpsAttackType::kJump, "jump"},
           {GpsAttackType::kRamp, "ramp"},
           {GpsAttackType::kFreeze, "freeze"},
           {GpsAttackType::kMeaconing, "meaconing"},
           {GpsAttackType::kTracking, "tracking"},
           {GpsAttackType::kJamming, "jamming"}}};
}

/// One attack on the fix stream. All times are flight times in seconds (the fix t_ns / 1e9).
/// The attack is active for start_s <= t < start_s + duration_s (duration_s = 0: until the end);
/// once it ends the genuine fixes come back. Attacks transform the fixes the receiver produces,
/// so they act only where genuine fixes exist (set gps.available_until_s < 0 for GPS over the
/// whole flight).
struct GpsAttackOptions {
  GpsAttackType type = GpsAttackType::kNone;
  double start_s = 60.0;
  double duration_s = 0.0;        ///< 0: until the end of the flight
  double magnitude_m = 50.0;      ///< jump: offset J
  double rate_mps = 2.0;          ///< ramp, tracking drag-off: offset growth v_s
  double direction_deg = 90.0;    ///< azimuth of the horizontal offset, from north towards east
  bool random_direction = false;  ///< draw the azimuth uniformly in [0, 360) from the seed
  double delay_s = 5.0;           ///< meaconing: replay delay
  double capture_s = 10.0;        ///< tracking: time reporting the true position before drag-off
  double jamming_growth_s = 5.0;  ///< jamming: time over which σ grows, then no fixes
  double jamming_noise_factor = 10.0;  ///< jamming: σ multiplier reached at the end of the growth

  template <class V>
  void Visit(V& v) {
    v("type", type, "none | jump | ramp | freeze | meaconing | tracking | jamming");
    v("start_s", start_s, "attack start time t0, s");
    v("duration_s", duration_s, "attack length, s; 0 = until the end of the flight");
    v("magnitude_m", magnitude_m, "jump: offset magnitude, m");
    v("rate_mps", rate_mps, "ramp and tracking drag-off: offset growth rate, m/s");
    v("direction_deg", direction_deg,
      "azimuth of the horizontal offset, from north towards east, deg");
    v("random_direction", random_direction, "draw the azimuth uniformly from the seed");
    v("delay_s", delay_s, "meaconing: delay of the replayed genuine stream, s");
    v("capture_s", capture_s, "tracking: seconds of true-position reports before the drag-off");
    v("jamming_growth_s", jamming_growth_s, "jamming: σ grows over this time, then no fixes, s");
    v("jamming_noise_factor", jamming_noise_factor,
      "jamming: σ multiplier at the end of the growth (linear in time)");
  }
  /// Throws InputError naming "<where>.<field>" (unknown type, negative rate, ...).
  void Validate(const std::string& where) const;
};

/// A GPS outage (dropout): no fixes for start_s <= t < end_s. start_s = end_s (the default)
/// is no outage. Combinable with an attack; re-acquisition after a long denial is an outage
/// followed by genuine fixes.
struct GpsOutageOptions {
  double start_s = 0.0;
  double end_s = 0.0;

  template <class V>
  void Visit(V& v) {
    v("start_s", start_s, "first time without fixes, s");
    v("end_s", end_s, "fixes return at this time, s (end_s = start_s: no outage)");
  }
  void Validate(const std::string& where) const;
};

/// The reported fix stream and its evaluation labels.
struct GpsFaultResult {
  std::vector<GpsFix> gps;     ///< reported fixes, time-ordered
  std::vector<bool> attacked;  ///< parallel to gps: the fix was produced inside the attack window
  Eigen::Vector3d offset_direction_N = Eigen::Vector3d::Zero();  ///< unit, horizontal (jump, ramp,
                                                                 ///< tracking); zero otherwise
};

/// Unit horizontal vector of azimuth `azimuth_deg` in N: north is the world x axis projected on the
/// plane perpendicular to g_N (the y axis if x is vertical), east = down × north. NED: (cos, sin,
/// 0).
Eigen::Vector3d HorizontalDirection(double azimuth_deg, const Eigen::Vector3d& g_N);

/// ApplyGpsFaults one fix at a time, for a simulator that streams its samples: the same fixes,
/// labels and random draws as the batch function on the same genuine stream. Holds only the
/// genuine fixes of the last meaconing delay.
class GpsFaultStream {
 public:
  /// Throws InputError for invalid options.
  GpsFaultStream(const GpsAttackOptions& attack, const GpsOutageOptions& outage,
                 const Eigen::Vector3d& g_N, std::uint64_t seed);

  /// The reported fix for the genuine fix `g` (fixes in time order), or nullopt when the attack
  /// or the outage suppresses it; *attacked is set to the fix's label. `p_true` is the true
  /// position at g.t_ns (only the tracking attack needs it; nullopt: unknown, an InputError for
  /// tracking).
  std::optional<GpsFix> Apply(const GpsFix& g, const std::optional<Eigen::Vector3d>& p_true,
                              bool* attacked);

  /// Unit horizontal offset direction (jump, ramp, tracking); zero otherwise.
  const Eigen::Vector3d& offset_direction_N() const { return offset_direction_N_; }
  /// Genuine fixes held for meaconing (bounded by the delay).
  std::size_t held() const { return history_.size(); }

 private:
  GpsAttackOptions attack_;
  GpsOutageOptions outage_;
  Rng noise_rng_;
  Eigen::Vector3d u_;
  Eigen::Vector3d offset_direction_N_;
  std::optional<Eigen::Vector3d> frozen_p_N_;
  std::deque<GpsFix> history_;  ///< genuine fixes from the latest one at or before t - delay
};

/// Applies the attack, then the outage, to the genuine fixes (time-ordered). For every fix at
/// time t inside the attack window (t0 = start_s, t_c = t0 + capture_s, u = the offset direction):
/// * jump:      p = p_genuine + J u;
/// * ramp:      p = p_genuine + v_s (t - t0) u;
/// * freeze:    p = position of the first genuine fix at or after t0 (R_p of the current fix);
/// * meaconing: the latest genuine fix with time <= t - delay, reported at t (dropped if none);
/// * tracking:  p = p_true(t) + n, n ~ N(0, R_p) drawn by the spoofer, plus v_s (t - t_c) u for
///              t >= t_c: no step at capture, then a drag-off ramp;
/// * jamming:   σ factor s(t) = 1 + (F - 1)(t - t0)/growth: p = p_genuine + √(s² - 1) n with
///              n ~ N(0, R_p), R_p ← s² R_p; no fixes once t - t0 >= growth.
/// `truth` (time-ordered) is interpolated at the fix times; only tracking needs it. Random draws
/// (direction, spoofer and jamming noise) come from `seed` alone, so the genuine streams are
/// untouched. Throws InputError for invalid options, or tracking without truth covering the fixes.
GpsFaultResult ApplyGpsFaults(const std::vector<GpsFix>& genuine,
                              const std::vector<TruthSample>& truth, const GpsAttackOptions& attack,
                              const GpsOutageOptions& outage, const Eigen::Vector3d& g_N,
                              std::uint64_t seed);

}  // namespace vigil
