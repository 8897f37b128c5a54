#include "vigil/link/live_stream.h"

#include <chrono>

namespace vigil {

LiveStream::LiveStream(StreamInfo info, std::size_t capacity, const std::atomic<bool>* stop)
    : info_(std::move(info)), capacity_(capacity), stop_(stop) {}

bool LiveStream::Next(StreamSample& sample) {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    if (stopped_ || (stop_ && stop_->load())) {
      if (!stopped_) stats_.left_at_stop = queue_.size();
      stopped_ = true;
      return false;
    }
    if (!queue_.empty()) break;
    // Woken by Push; the timeout only bounds how late a stop flag set by a signal is seen.
    cv_.wait_for(lock, std::chrono::milliseconds(50));
  }
  Item item = std::move(queue_.front());
  queue_.pop_front();
  sample = std::move(item.sample);
  if (sample.kind == SampleKind::kImu) {
    last_imu_rx_ns_ = item.rx_ns;
    last_imu_ = sample.imu;
  }
  return true;
}

void LiveStream::Push(const StreamSample& sample, TimeNs rx_ns) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopped_) return;
    ++stats_.pushed;
    if (queue_.size() >= capacity_) {
      ++stats_.dropped_full;
      return;
    }
    queue_.push_back({sample, rx_ns});
    stats_.peak_queued = std::max(stats_.peak_queued, queue_.size());
  }
  cv_.notify_one();
}

void LiveStream::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!stopped_) stats_.left_at_stop = queue_.size();
    stopped_ = true;
  }
  cv_.notify_all();
}

LiveStreamStats LiveStream::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace vigil
