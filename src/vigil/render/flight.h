// Rendering a whole simulated flight: camera frames at a fixed rate on the truth samples (the
// simulator's truth is at every IMU sample, so 20 Hz over 200 Hz IMU is every 10th sample), each
// frame rendered from the true pose, with the poses over the exposure interpolated from the truth
// for motion blur; the frames go to a callback or to an EuRoC-style camera folder.
#pragma once

#include <cstddef>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "vigil/render/renderer.h"
#include "vigil/sensors/types.h"

namespace vigil {

/// Indices of the truth samples nearest to the camera ticks t_0 + j / rate_hz, for every tick
/// within [t_0, t_last] (t_0 = the first sample's time). Requires strictly increasing truth;
/// throws InputError when truth is empty or rate_hz is not positive.
std::vector<std::size_t> CameraSampleIndices(const std::vector<TruthSample>& truth, double rate_hz);

/// The body pose at t_ns: positions interpolated linearly, attitudes by slerp between the
/// bracketing truth samples; clamped to the first / last sample outside the truth's span.
BodyPose InterpolatePose(const std::vector<TruthSample>& truth, TimeNs t_ns);

using FrameSink = std::function<void(TimeNs t_ns, const cv::Mat& image)>;

/// Renders the camera frames of a flight in time order and hands each to `sink` (frames are not
/// kept: a 120 s flight at 20 Hz is 2400 images). Returns the number of frames.
std::size_t RenderFlight(const GroundRenderer& renderer, const std::vector<TruthSample>& truth,
                         double camera_rate_hz, const FrameSink& sink);

/// Same, writing the frames as an EuRoC camera folder `cam_dir` (e.g. <root>/mav0/cam0) with the
/// renderer's camera calibration in sensor.yaml.
std::size_t RenderFlightToFolder(const GroundRenderer& renderer,
                                 const std::vector<TruthSample>& truth, double camera_rate_hz,
                                 const std::string& cam_dir);

}  // namespace vigil
