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
    case SampleKind::kBaro:
      return baro.t_ns;
    case SampleKind::kAirspeed:
      return airspeed.t_ns;
    case SampleKind::kMag:
      return mag.t_ns;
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
  info_.has_baro = !data.baro.empty();
  info_.has_airspeed = !data.airspeed.empty();
  info_.has_mag = !data.mag.empty();
  info_.mag_declination_deg = data.mag_declination_deg;
  info_.mag_sigma_relative = data.mag_sigma_relative;
  info_.baro_sigma_m = data.baro_sigma_m;
  info_.airspeed_sigma_mps = data.airspeed_sigma_mps;
  info_.zero_sideslip = data.zero_sideslip;
  info_.mag_axes_stated = data.mag_axes_stated;
  info_.gps_labelled = !data.gps_attacked.empty();
  info_.warnings = data.warnings;
  if (!data.frames.empty()) info_.last_frame_t_ns = data.frames.back().t_ns;
  if (data.imu.size() > 1) {
    info_.duration_s = ToSeconds(data.imu.back().t_ns - data.imu.front().t_ns);
  }
}

bool DatasetStream::Next(StreamSample& s) {
  constexpr TimeNs kEnd = std::numeric_limits<TimeNs>::max();
  // Candidates in the tie order of SampleKind: the first smallest time wins.
  auto at = [&](const auto& v, std::size_t i) { return i < v.size() ? v[i].t_ns : kEnd; };
  const std::array<TimeNs, 7> t = {at(data_.truth, truth_), at(data_.imu, imu_),
                                   at(data_.gps, gps_),     at(data_.frames, frame_),
                                   at(data_.baro, baro_),   at(data_.airspeed, airspeed_),
                                   at(data_.mag, mag_)};
  const std::array<bool, 7> present = {
      truth_ < data_.truth.size(),  imu_ < data_.imu.size(),   gps_ < data_.gps.size(),
      frame_ < data_.frames.size(), baro_ < data_.baro.size(), airspeed_ < data_.airspeed.size(),
      mag_ < data_.mag.size()};
  int best = -1;
  for (int k = 0; k < 7; ++k) {
    if (present[k] && (best < 0 || t[k] < t[best])) best = k;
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
    case 3:
      s.kind = SampleKind::kFrame;
      s.frame = data_.frames[frame_++];
      break;
    case 4:
      s.kind = SampleKind::kBaro;
      s.baro = data_.baro[baro_++];
      break;
    case 5:
      s.kind = SampleKind::kAirspeed;
      s.airspeed = data_.airspeed[airspeed_++];
      break;
    default:
      s.kind = SampleKind::kMag;
      s.mag = data_.mag[mag_++];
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
  d.mag_declination_deg = info.mag_declination_deg;
  d.mag_sigma_relative = info.mag_sigma_relative;
  d.baro_sigma_m = info.baro_sigma_m;
  d.airspeed_sigma_mps = info.airspeed_sigma_mps;
  d.zero_sideslip = info.zero_sideslip;
  d.mag_axes_stated = info.mag_axes_stated;
  return d;
}

}  // namespace vigil
