// Threads for the callers of the core library (the core starts none): a ForEachIndex that runs
// the bodies on a fixed number of threads, for RunMonteCarloCase and the bench.
#pragma once

#include "vigil/core/for_each_index.h"

namespace vigil {

/// Runs body(0) … body(count − 1) on min(jobs, count) threads (the calling one among them),
/// each index once, in no particular order; waits for all. The first exception a body throws is
/// rethrown after every thread has finished. jobs < 1 counts as 1.
ForEachIndex ParallelForEach(int jobs);

}  // namespace vigil
