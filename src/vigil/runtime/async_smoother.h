// A back end on a thread of its own (issue 14: it "runs behind the front end, never blocking the
// IMU-rate output"; backend.thread). The caller's calls are queued and applied on a worker thread
// in their order; Step() queues the solve and returns; TakeWritten() hands over what the worker
// has released; Live() is shaped here, on the caller's thread, from the filter's outputs alone
// (LiveOutputShaper), so that no call of the IMU-rate path waits for a solve. The inner smoother
// is given exactly the calls, in exactly the order, it would be given without the thread: its
// written trajectory is the same sample for sample and only reaches the caller later.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <variant>
#include <vector>

#include "vigil/pipeline/smoother.h"

namespace vigil {

class AsyncSmoother : public TrajectorySmoother {
 public:
  /// Runs `inner` on a worker thread. The live output is shaped with `options`'
  /// max_correction_mps and reset_threshold_m (as the inner back end would). The worker is woken
  /// once `wake_every` calls wait (and by Finish): nothing the caller needs now depends on the
  /// back end, and a wake-up per IMU sample would compete for the cores with the run loop and the
  /// camera (512 calls: about 1.3 s of flight at 200 Hz). At most `max_queued` calls wait: a
  /// caller faster than the back end (an offline run at a hundred times real time) waits
  /// there, so memory stays bounded (8192 calls: about 14 s of flight, a few MB; an offline run
  /// fills it in about 0.1 s, longer than a solve).
  AsyncSmoother(std::unique_ptr<TrajectorySmoother> inner, const BackendOptions& options,
                std::size_t wake_every = 512, std::size_t max_queued = 8192);
  /// Stops the worker (after the calls already queued) and joins it.
  ~AsyncSmoother() override;
  AsyncSmoother(const AsyncSmoother&) = delete;
  AsyncSmoother& operator=(const AsyncSmoother&) = delete;

  void OnKeyframeStart(const KeyframeStart& start) override;
  void OnKeyframeLink(const KeyframeLink& link) override;
  void OnAnchoredFix(const AnchoredFix& fix) override;
  void OnImu(const ImuSample& imu) override;
  void AddEstimate(const EstimateSample& estimate,
                   const std::optional<KeyframePose>& keyframe) override;
  /// Queues the inner Step() and returns at once.
  void Step() override;
  /// Waits for the worker to apply every queued call, then finishes the inner smoother (its last
  /// solve) on this thread. An exception the inner smoother threw on the worker is rethrown here
  /// (or at the next call).
  void Finish() override;
  void TakeWritten(std::vector<PoseSample>* out) override;
  LiveOutput Live(const NavOutput& out) override;
  /// The inner smoother's statistics (waits for a solve in progress) with the live output's
  /// from this side.
  SmootherStats stats() const override;

 private:
  struct Estimate {
    EstimateSample estimate;
    std::optional<KeyframePose> keyframe;
  };
  struct StepCall {};
  using Call =
      std::variant<KeyframeStart, KeyframeLink, AnchoredFix, ImuSample, Estimate, StepCall>;

  void Push(Call call);
  void Apply(const Call& call);
  void Run();
  void Stop();
  void RethrowWorkerError();

  std::unique_ptr<TrajectorySmoother> inner_;
  LiveOutputShaper live_;
  const std::size_t wake_every_, max_queued_;

  mutable std::mutex queue_mutex_;    ///< guards the members from here to inner_mutex_
  std::condition_variable work_cv_;   ///< the worker waits for calls
  std::condition_variable space_cv_;  ///< callers wait for room, Finish for the drain
  /// The calls waiting, in order. The worker swaps it with its own emptied batch, so both
  /// buffers keep their capacity and a queued call costs no allocation (a deque of these large
  /// calls allocated, and the worker freed, one block per call).
  std::vector<Call> queue_;
  std::vector<PoseSample> written_;  ///< released by the inner smoother, not yet taken
  bool stopping_ = false;
  bool busy_ = false;      ///< the worker is applying a batch
  bool finished_ = false;  ///< Finish was called
  bool flush_ = false;     ///< Finish is waiting: apply whatever waits, however little
  /// What the inner smoother threw on the worker: rethrown at every later call; nothing more is
  /// applied to it.
  std::exception_ptr error_;

  mutable std::mutex inner_mutex_;  ///< held while the inner smoother is called
  std::thread worker_;
};

/// The back end for a run (backend/backend.h), on a thread of its own when options.thread says
/// so; `auto_thread` is what `auto` means for this caller (vigil live: always; vigil run and
/// Python's run: when the machine has a second core for it).
std::unique_ptr<TrajectorySmoother> MakeBackend(const BackendOptions& options, bool auto_thread);

}  // namespace vigil
