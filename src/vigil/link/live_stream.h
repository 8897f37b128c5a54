// A SampleStream fed while it is read (issue 16): the MAVLink reader and the camera push samples
// from their threads as they arrive, and the run loop (pipeline/stream_run.h RunStream) takes them
// in arrival order, waiting when there is none. The queue is bounded: when the loop falls behind
// by `capacity` samples, the newest are dropped and counted, so memory stays bounded however long
// the flight and however slow the machine.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>

#include "vigil/sensors/stream.h"

namespace vigil {

struct LiveStreamStats {
  std::uint64_t pushed = 0;
  std::uint64_t dropped_full = 0;  ///< pushed while the queue was full: lost
  std::uint64_t left_at_stop = 0;  ///< still queued when the stream was stopped
  std::size_t peak_queued = 0;
};

class LiveStream : public SampleStream {
 public:
  /// `stop` (may be null) is polled while waiting: set it (e.g. from a signal handler) to end
  /// the stream.
  LiveStream(StreamInfo info, std::size_t capacity, const std::atomic<bool>* stop);

  const StreamInfo& info() const override { return info_; }
  /// Replaces the header before the run loop reads it (a live stream learns its gravity from
  /// the first fix); not while the stream is being read.
  void SetInfo(const StreamInfo& info) { info_ = info; }
  /// The next sample; blocks until one arrives. False once stopped (Stop or `stop`).
  bool Next(StreamSample& sample) override;

  /// From any thread. `rx_ns`: when it arrived (companion clock), for the latency figures.
  void Push(const StreamSample& sample, TimeNs rx_ns);
  /// Ends the stream (from any thread): Next returns false from now on.
  void Stop();

  /// Arrival time of the last IMU sample Next handed out, and its time stamp (for the latency
  /// from arrival to output; called on the reading thread).
  TimeNs last_imu_rx_ns() const { return last_imu_rx_ns_; }
  TimeNs last_imu_t_ns() const { return last_imu_.t_ns; }
  /// The last IMU sample Next handed out (its rate is the output's angular rate).
  const ImuSample& last_imu() const { return last_imu_; }
  LiveStreamStats stats() const;

 private:
  struct Item {
    StreamSample sample;
    TimeNs rx_ns;
  };
  StreamInfo info_;
  std::size_t capacity_;
  const std::atomic<bool>* stop_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  bool stopped_ = false;
  LiveStreamStats stats_;
  TimeNs last_imu_rx_ns_ = 0;
  ImuSample last_imu_;
};

}  // namespace vigil
