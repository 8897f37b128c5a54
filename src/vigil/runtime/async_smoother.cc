#include "vigil/runtime/async_smoother.h"

#include <algorithm>
#include <stdexcept>
#include <utility>

#include "vigil/backend/backend.h"

namespace vigil {

AsyncSmoother::AsyncSmoother(std::unique_ptr<TrajectorySmoother> inner,
                             const BackendOptions& options, std::size_t wake_every,
                             std::size_t max_queued)
    : inner_(std::move(inner)),
      live_(options.max_correction_mps, options.reset_threshold_m),
      wake_every_(std::max<std::size_t>(1, wake_every)),
      max_queued_(std::max(wake_every_, max_queued)) {
  if (!inner_) throw std::invalid_argument("AsyncSmoother: no back end to run");
  queue_.reserve(wake_every_);
  worker_ = std::thread([this] { Run(); });
}

AsyncSmoother::~AsyncSmoother() { Stop(); }

void AsyncSmoother::Stop() {
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    stopping_ = true;
  }
  work_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void AsyncSmoother::RethrowWorkerError() {
  std::exception_ptr e;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    e = error_;
  }
  if (e) std::rethrow_exception(e);
}

void AsyncSmoother::Push(Call call) {
  RethrowWorkerError();
  bool wake = false;
  {
    std::unique_lock<std::mutex> lock(queue_mutex_);
    if (finished_) throw std::logic_error("AsyncSmoother: a call after Finish");
    space_cv_.wait(lock, [&] { return queue_.size() < max_queued_ || error_ || stopping_; });
    queue_.push_back(std::move(call));
    wake = queue_.size() == wake_every_;
  }
  if (wake) work_cv_.notify_one();
}

void AsyncSmoother::Apply(const Call& call) {
  struct Visitor {
    TrajectorySmoother& s;
    void operator()(const KeyframeStart& c) const { s.OnKeyframeStart(c); }
    void operator()(const KeyframeLink& c) const { s.OnKeyframeLink(c); }
    void operator()(const AnchoredFix& c) const { s.OnAnchoredFix(c); }
    void operator()(const ImuSample& c) const { s.OnImu(c); }
    void operator()(const Estimate& c) const { s.AddEstimate(c.estimate, c.keyframe); }
    void operator()(const StepCall&) const { s.Step(); }
  };
  std::visit(Visitor{*inner_}, call);
}

void AsyncSmoother::Run() {
  std::vector<Call> batch;
  for (;;) {
    batch.clear();
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      work_cv_.wait(lock, [&] {
        return queue_.size() >= wake_every_ || ((flush_ || stopping_) && !queue_.empty()) ||
               stopping_;
      });
      if (queue_.empty()) return;  // stopping, and nothing left to apply
      batch.swap(queue_);
      if (error_) continue;  // the inner smoother failed: nothing more is applied to it
      busy_ = true;
    }
    space_cv_.notify_all();
    std::vector<PoseSample> released;
    std::exception_ptr error;
    {
      std::lock_guard<std::mutex> lock(inner_mutex_);
      try {
        for (const Call& call : batch) Apply(call);
        inner_->TakeWritten(&released);
      } catch (...) {
        error = std::current_exception();
      }
    }
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      written_.insert(written_.end(), released.begin(), released.end());
      busy_ = false;
      if (error) {
        error_ = error;
        queue_.clear();
      }
    }
    space_cv_.notify_all();
  }
}

void AsyncSmoother::OnKeyframeStart(const KeyframeStart& start) { Push(start); }
void AsyncSmoother::OnKeyframeLink(const KeyframeLink& link) { Push(link); }
void AsyncSmoother::OnAnchoredFix(const AnchoredFix& fix) { Push(fix); }
void AsyncSmoother::OnImu(const ImuSample& imu) { Push(imu); }
void AsyncSmoother::AddEstimate(const EstimateSample& estimate,
                                const std::optional<KeyframePose>& keyframe) {
  Push(Estimate{estimate, keyframe});
}
void AsyncSmoother::Step() { Push(StepCall{}); }

void AsyncSmoother::Finish() {
  {
    std::unique_lock<std::mutex> lock(queue_mutex_);
    flush_ = true;
    work_cv_.notify_all();
    space_cv_.wait(lock, [&] { return (queue_.empty() && !busy_) || error_; });
    finished_ = true;
  }
  Stop();
  RethrowWorkerError();
  // The worker has stopped: the inner smoother is this thread's alone.
  std::lock_guard<std::mutex> inner(inner_mutex_);
  inner_->Finish();
  std::vector<PoseSample> released;
  inner_->TakeWritten(&released);
  std::lock_guard<std::mutex> lock(queue_mutex_);
  written_.insert(written_.end(), released.begin(), released.end());
}

void AsyncSmoother::TakeWritten(std::vector<PoseSample>* out) {
  RethrowWorkerError();
  std::lock_guard<std::mutex> lock(queue_mutex_);
  out->insert(out->end(), written_.begin(), written_.end());
  written_.clear();
}

LiveOutput AsyncSmoother::Live(const NavOutput& out) { return live_.Next(out.estimate); }

SmootherStats AsyncSmoother::stats() const {
  SmootherStats s;
  {
    std::lock_guard<std::mutex> lock(inner_mutex_);
    s = inner_->stats();
  }
  s.resets = live_.resets();
  s.live_step_max_m = live_.live_step_max_m();
  s.filter_step_max_m = live_.filter_step_max_m();
  return s;
}

std::unique_ptr<TrajectorySmoother> MakeBackend(const BackendOptions& options, bool auto_thread) {
  auto backend = std::make_unique<Backend>(options);
  const bool thread = options.thread == BackendThread::kOn ||
                      (options.thread == BackendThread::kAuto && auto_thread);
  if (!thread) return backend;
  return std::make_unique<AsyncSmoother>(std::move(backend), options);
}

}  // namespace vigil
