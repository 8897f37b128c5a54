// The autopilot's clock seen from the companion computer (issue 16). The autopilot stamps its
// sensor messages in its own time (since boot); the camera wired to the companion is stamped in
// the companion's. ClockSync maps one into the other, t_autopilot = a + b · t_companion, from the
// MAVLink TIMESYNC exchange (request: tc1 = 0, ts1 = the sender's time; answer: tc1 = the
// answerer's time, ts1 copied), or from a configured offset. A rate b other than 1 covers clocks
// that drift apart, and a replay played faster than real time (vigil replay --speed).
//
// Each answer gives one pair (midpoint of the request's round trip, the autopilot's time), good
// to half the round trip. The fit keeps the answers with the shortest round trips among the most
// recent ones, since queueing only ever adds delay.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>

#include "vigil/core/time.h"

namespace vigil {

enum class ClockSource { kNone, kFixed, kTimesync, kArrival };
/// "none", "fixed", "timesync", "arrival".
const char* ToString(ClockSource source);

class ClockSync {
 public:
  /// `fixed_offset_ns`: t_autopilot = t_companion + offset, never estimated.
  explicit ClockSync(std::optional<TimeNs> fixed_offset_ns = std::nullopt);

  /// An answer to a request of ours: ts1 = our time at sending, tc1 = the autopilot's at
  /// answering, received at our time `now_ns`. Answers older than max_rtt_ns are ignored.
  void OnAnswer(TimeNs ts1_ns, TimeNs tc1_ns, TimeNs now_ns);
  /// A sensor message stamped `autopilot_ns` that arrived at our `now_ns`: until TIMESYNC answers,
  /// the mapping is the largest autopilot − arrival difference seen (the offset less the
  /// transport's smallest delay).
  void OnArrival(TimeNs autopilot_ns, TimeNs now_ns);

  /// Whether a mapping is known.
  bool known() const { return source_ != ClockSource::kNone; }
  ClockSource source() const { return source_; }
  /// The companion's time `companion_ns` in the autopilot's clock (requires known()).
  TimeNs ToAutopilot(TimeNs companion_ns) const;
  /// The inverse.
  TimeNs ToCompanion(TimeNs autopilot_ns) const;
  /// Rate b of the fit (1 until two answers span at least min_span_ns).
  double rate() const { return b_; }
  /// Round trip of the best answer in the window, ns (-1 before one).
  TimeNs best_rtt_ns() const { return best_rtt_ns_; }
  std::size_t answers() const { return answers_; }

  static constexpr std::size_t kWindow = 32;           ///< answers kept
  static constexpr TimeNs kMaxRttNs = 200'000'000;     ///< answers slower than 0.2 s ignored
  static constexpr TimeNs kMinSpanNs = 2'000'000'000;  ///< a rate is fitted over ≥ 2 s

 private:
  struct Pair {
    TimeNs companion_ns, autopilot_ns, rtt_ns;
  };
  void Fit();

  ClockSource source_ = ClockSource::kNone;
  std::deque<Pair> pairs_;
  // t_autopilot = a_ns_ + b_ (t_companion - ref_ns_): referenced so that doubles keep ns.
  TimeNs ref_ns_ = 0;
  double a_ns_ = 0.0;
  double b_ = 1.0;
  TimeNs best_rtt_ns_ = -1;
  std::size_t answers_ = 0;
  std::optional<TimeNs> arrival_offset_ns_;
};

}  // namespace vigil
