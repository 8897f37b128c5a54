// Sample streams: a run's inputs one sample at a time, in time order, so that no caller has to
// hold a whole flight (a 1-hour flight is 720 000 IMU samples, as many truth samples and 72 000
// camera frames). A stream is the simulator (sim/simulator.h SimulationStream), or an in-memory
// Dataset (DatasetStream) for the readers and callers that have one.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "vigil/sensors/camera.h"
#include "vigil/sensors/types.h"

namespace vigil {

enum class SampleKind { kTruth, kImu, kGps, kFrame, kBaro, kAirspeed, kMag };

/// One sample of a stream; only the member of `kind` is meaningful.
struct StreamSample {
  SampleKind kind = SampleKind::kImu;
  TruthSample truth;
  ImuSample imu;
  GpsFix gps;
  bool gps_attacked = false;  ///< evaluation label of a simulated attack; never used to navigate
  CameraFrame frame;
  BaroSample baro;
  AirspeedSample airspeed;
  MagSample mag;

  TimeNs t_ns() const;
};

/// What a stream knows before its first sample (the Dataset's fields other than the samples).
struct StreamInfo {
  std::string name;
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);
  std::optional<ImuNoise> imu_noise;
  std::optional<CameraOptions> camera;
  double pixel_sigma_px = 0.7;
  /// GPS fixes reach the navigator this long after their time of validity, s (the stream gives
  /// them at their time of validity; the run delays them).
  double gps_latency_s = 0.0;
  bool has_frames = false;    ///< the stream carries camera frames
  bool has_truth = false;     ///< the stream carries ground truth (for evaluation)
  bool has_gps = false;       ///< the stream carries GPS fixes (somewhere, not necessarily first)
  bool has_baro = false;      ///< the stream carries barometer samples
  bool has_airspeed = false;  ///< the stream carries airspeed samples
  bool has_mag = false;       ///< the stream carries magnetometer samples
  /// Magnetic declination at the flight, deg east, when the data states it (the simulator: its
  /// field's; a user would look it up in a world magnetic model): the filter's
  /// estimator.mag.declination_deg when that is nan.
  std::optional<double> mag_declination_deg;
  /// The magnetometer's error per axis, fraction of the field, when the data states it
  /// (Dataset::mag_sigma_relative): the filter's when estimator.mag.sigma_from_dataset.
  std::optional<double> mag_sigma_relative;
  /// The barometer's white noise, m, when the data states it (Dataset::baro_sigma_m): the
  /// filter's when estimator.baro.sigma_from_dataset.
  std::optional<double> baro_sigma_m;
  /// The pitot's white noise, m/s, when the data states it (Dataset::airspeed_sigma_mps): the
  /// filter's when estimator.airspeed.sigma_from_dataset.
  std::optional<double> airspeed_sigma_mps;
  /// Dataset::zero_sideslip: the vehicle flies with zero sideslip against the air, when stated.
  std::optional<bool> zero_sideslip;
  bool mag_axes_stated = false;  ///< Dataset::mag_axes_stated
  bool gps_labelled = false;     ///< the fixes carry attack labels (simulated data)
  /// Time of the last camera frame when known in advance (run.end_at_last_frame).
  std::optional<TimeNs> last_frame_t_ns;
  /// Expected time span of the stream, s, for progress; NaN when unknown.
  double duration_s = std::numeric_limits<double>::quiet_NaN();
  /// What the producer found questionable but not fatal (Dataset::warnings), known up front.
  std::vector<std::string> warnings;
};

class SampleStream {
 public:
  virtual ~SampleStream() = default;
  virtual const StreamInfo& info() const = 0;
  /// The next sample, in time order; at equal times truth, then IMU, then GPS, then frames, then
  /// baro, airspeed, magnetometer.
  /// False at the end of the stream.
  virtual bool Next(StreamSample& sample) = 0;
};

/// A stream over a Dataset held by the caller (it must outlive the stream).
class DatasetStream : public SampleStream {
 public:
  explicit DatasetStream(const Dataset& data);
  const StreamInfo& info() const override { return info_; }
  bool Next(StreamSample& sample) override;

 private:
  const Dataset& data_;
  StreamInfo info_;
  std::size_t truth_ = 0, imu_ = 0, gps_ = 0, frame_ = 0, baro_ = 0, airspeed_ = 0, mag_ = 0;
};

/// The stream's metadata as an empty Dataset (for components that take a Dataset's header, such
/// as the integrity gate): no samples, except one empty frame standing for "has frames".
Dataset HeaderDataset(const StreamInfo& info);

}  // namespace vigil
