// Where a run's map-matched fixes come from (issue 13): the run loop (pipeline/stream_run.h)
// shows a MapFixSource the stream's truth (a simulated camera renders from it) and, after every
// IMU sample, the navigator's newest output (the prior of the match: where to search, how to
// orthorectify); the source returns the fixes it has made, which the loop pushes into the
// navigator. The matcher itself is in the vision library (map/map_matcher.h), which this core
// header does not depend on.
#pragma once

#include <vector>

#include "vigil/core/time.h"
#include "vigil/navigator/navigator.h"
#include "vigil/sensors/types.h"

namespace vigil {

class MapFixSource {
 public:
  virtual ~MapFixSource() = default;
  /// Every truth sample of the stream, in time order (evaluation and simulated images only).
  virtual void OnTruth(const TruthSample& truth) { (void)truth; }
  /// After the IMU sample at t_ns has been pushed: the fixes made from images up to t_ns, given
  /// the navigator's newest output (null before it has started).
  virtual std::vector<MapFix> Poll(TimeNs t_ns, const NavOutput* latest) = 0;
  /// The filter's report on each fix pushed (accepted, gated or refused), at the fix's time.
  virtual void OnUpdate(const UpdateReport& report) { (void)report; }
};

}  // namespace vigil
