#include "vigil/render/flight.h"

#include <algorithm>
#include <cmath>

#include "vigil/core/error.h"
#include "vigil/core/validate.h"
#include "vigil/render/image_folder.h"

namespace vigil {

std::vector<std::size_t> CameraSampleIndices(const std::vector<TruthSample>& truth,
                                             double rate_hz) {
  if (truth.empty()) throw InputError("render flight: the dataset has no truth samples");
  RequirePositive(rate_hz, "render", "camera_rate_hz");
  for (std::size_t i = 1; i < truth.size(); ++i) {
    if (truth[i].t_ns <= truth[i - 1].t_ns) {
      throw InputError("render flight: truth sample " + std::to_string(i) + " (t = " +
                       std::to_string(truth[i].t_ns) + " ns) does not follow the previous one");
    }
  }
  const TimeNs t0 = truth.front().t_ns;
  const TimeNs t_last = truth.back().t_ns;
  std::vector<std::size_t> indices;
  std::size_t k = 0;
  for (std::int64_t j = 0;; ++j) {
    // Exact integer ticks: j·1e9/rate rounded to ns (20 Hz: multiples of 50 ms).
    const TimeNs tick = t0 + FromSeconds(static_cast<double>(j) / rate_hz);
    if (tick > t_last) break;
    while (k + 1 < truth.size() && truth[k + 1].t_ns <= tick) ++k;
    std::size_t best = k;
    if (k + 1 < truth.size() && truth[k + 1].t_ns - tick < tick - truth[k].t_ns) best = k + 1;
    if (indices.empty() || best != indices.back()) indices.push_back(best);
  }
  return indices;
}

BodyPose InterpolatePose(const std::vector<TruthSample>& truth, TimeNs t_ns) {
  VIGIL_CHECK(!truth.empty(), "InterpolatePose needs truth samples");
  auto pose_of = [](const TruthSample& s) {
    return BodyPose{s.q_BN.normalized().toRotationMatrix(), s.p_NB};
  };
  if (t_ns <= truth.front().t_ns) return pose_of(truth.front());
  if (t_ns >= truth.back().t_ns) return pose_of(truth.back());
  const auto after = std::upper_bound(truth.begin(), truth.end(), t_ns,
                                      [](TimeNs t, const TruthSample& s) { return t < s.t_ns; });
  const TruthSample& b = *after;
  const TruthSample& a = *(after - 1);
  const double s = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  BodyPose pose;
  pose.p_NB = a.p_NB + s * (b.p_NB - a.p_NB);
  pose.R_BN = a.q_BN.normalized().slerp(s, b.q_BN.normalized()).toRotationMatrix();
  return pose;
}

std::size_t RenderFlight(const GroundRenderer& renderer, const std::vector<TruthSample>& truth,
                         double camera_rate_hz, const FrameSink& sink) {
  const std::vector<std::size_t> indices = CameraSampleIndices(truth, camera_rate_hz);
  const std::vector<TimeNs> offsets = renderer.ExposureOffsets();
  std::vector<BodyPose> poses;
  for (const std::size_t i : indices) {
    const TruthSample& s = truth[i];
    poses.clear();
    for (const TimeNs dt : offsets) {
      poses.push_back(dt == 0 ? BodyPose{s.q_BN.normalized().toRotationMatrix(), s.p_NB}
                              : InterpolatePose(truth, s.t_ns + dt));
    }
    sink(s.t_ns, renderer.RenderSensor(s.t_ns, poses));
  }
  return indices.size();
}

std::size_t RenderFlightToFolder(const GroundRenderer& renderer,
                                 const std::vector<TruthSample>& truth, double camera_rate_hz,
                                 const std::string& cam_dir) {
  ImageFolderWriter writer(cam_dir, renderer.camera().options(), camera_rate_hz);
  return RenderFlight(renderer, truth, camera_rate_hz,
                      [&](TimeNs t_ns, const cv::Mat& image) { writer.Write(t_ns, image); });
}

}  // namespace vigil
