#include "vigil/sensors/stream.h"

#include <array>

namespace vigil {

TimeNs StreamSample::t_ns() const {
  switch (kind) {
    case SampleKind::kTruth:
      return truth.t_ns;
    case SampleKind::kImu:
      return imu.t_ns;
    case SampleKind::kGps:
      return gps.t_ns;
    case SampleKind::kFrame:
      return frame.t_ns;
  }
  return 0;
}

DatasetStream::DatasetStream(const Dataset& data) : data_(data) {
  info_.name = data.name;
  info_.g_N = data.g_N;
  info_.imu_noise = data.imu_noise;
  info_.camera = data.camera;
  info_.pixel_sigma_px = data.pixel_sigma_px;
  info_.gps_latency_s = data.gps_latency_s;
  info_.has_frames = !data.frames.empty();
  info_.has_truth = !data.truth.empty();
  info_.has_gps = !data.gps.empty();
  info_.gps_labelled = !data.gps_attacked.empty();
  info_.warnings = data.warnings;
  if (!data.frames.empty()) info_.last_frame_t_ns = data.frames.back().t_ns;
  if (data.imu.size() > 1) {
    info_.duration_s = ToSeconds(data.imu.back().t_ns - data.imu.front().t_ns);
  }
}

bool DatasetStream::Next(StreamSample& s) {
  constexpr TimeNs kEnd = std::numeric_limits<TimeNs>::max();
  // Candidates in the tie order truth, IMU, GPS, frame: the first smallest time wins.
  const std::array<TimeNs, 4> t = {truth_ < data_.truth.size() ? data_.truth[truth_].t_ns : kEnd,
                                   imu_ < data_.imu.size() ? data_.imu[imu_].t_ns : kEnd,
                                   gps_ < data_.gps.size() ? data_.gps[gps_].t_ns : kEnd,
                                   frame_ < data_.frames.size() ? data_.frames[frame_].t_ns : kEnd};
  int best = -1;
  for (int k = 0; k < 4; ++k) {
    const bool present =
        (k == 0 && truth_ < data_.truth.size()) || (k == 1 && imu_ < data_.imu.size()) ||
        (k == 2 && gps_ < data_.gps.size()) || (k == 3 && frame_ < data_.frames.size());
    if (present && (best < 0 || t[k] < t[best])) best = k;
  }
  if (best < 0) return false;
  switch (best) {
    case 0:
      s.kind = SampleKind::kTruth;
      s.truth = data_.truth[truth_++];
      break;
    case 1:
      s.kind = SampleKind::kImu;
      s.imu = data_.imu[imu_++];
      break;
    case 2:
      s.kind = SampleKind::kGps;
      s.gps_attacked = gps_ < data_.gps_attacked.size() && data_.gps_attacked[gps_];
      s.gps = data_.gps[gps_++];
      break;
    default:
      s.kind = SampleKind::kFrame;
      s.frame = data_.frames[frame_++];
      break;
  }
  return true;
}

Dataset HeaderDataset(const StreamInfo& info) {
  Dataset d;
  d.name = info.name;
  d.g_N = info.g_N;
  d.imu_noise = info.imu_noise;
  d.camera = info.camera;
  d.pixel_sigma_px = info.pixel_sigma_px;
  d.gps_latency_s = info.gps_latency_s;
  if (info.has_frames) d.frames.emplace_back();
  d.warnings = info.warnings;
  return d;
}

}  // namespace vigil
