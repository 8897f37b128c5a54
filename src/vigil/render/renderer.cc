#include "vigil/render/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "vigil/core/error.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"
#include "vigil/render/noise.h"

namespace vigil {
namespace {

// Side of the surface patch one pixel covers: the longer of the two ray differentials
// dP = t (dd - d (n·dd)/(n·d)) carried to the hit plane with normal n (Igehy's ray differentials).
inline double Footprint(double t, const Eigen::Vector3d& d, const Eigen::Vector3d& n,
                        const Eigen::Vector3d& dd_u, const Eigen::Vector3d& dd_v) {
  const double nd = n.dot(d);
  if (std::abs(nd) < 1e-9) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d du = t * (dd_u - d * (n.dot(dd_u) / nd));
  const Eigen::Vector3d dv = t * (dd_v - d * (n.dot(dd_v) / nd));
  return std::sqrt(std::max(du.squaredNorm(), dv.squaredNorm()));
}

}  // namespace

GroundRenderer::GroundRenderer(const RenderOptions& options, const Camera& camera)
    : GroundRenderer(options, camera, [&] {
        options.Validate("render");
        return LoadGroundTexture(options.texture);
      }()) {}

GroundRenderer::GroundRenderer(const RenderOptions& options, const Camera& camera,
                               std::shared_ptr<const GroundTexture> texture)
    : options_(options),
      camera_(camera),
      texture_(std::move(texture)),
      world_((options.Validate("render"), options.world), options.terrain, options.city) {
  VIGIL_CHECK(texture_ != nullptr, "GroundRenderer needs a texture");
  const int w = camera_.options().width;
  const int h = camera_.options().height;
  rays_C_.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      bool converged = true;
      Eigen::Vector3d ray = camera_.Unproject(Eigen::Vector2d(u, v), &converged);
      // A pixel whose undistortion fails (beyond where a radtan model folds back) sees nothing.
      if (!converged || !ray.allFinite()) ray = Eigen::Vector3d::Constant(nan);
      rays_C_[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) +
              static_cast<std::size_t>(u)] = ray;
    }
  }
}

double GroundRenderer::Gain(TimeNs t_ns) const {
  const double a = options_.exposure_gain_min;
  const double b = options_.exposure_gain_max;
  if (a == b) return a;
  const double phase = 2.0 * kPi * ToSeconds(t_ns) / options_.exposure_period_s;
  return a + (b - a) * 0.5 * (1.0 - std::cos(phase));
}

std::vector<TimeNs> GroundRenderer::ExposureOffsets() const {
  const int n = options_.motion_blur ? options_.motion_blur_samples : 1;
  if (n == 1) return {0};
  std::vector<TimeNs> offsets;
  for (int k = 0; k < n; ++k) {
    const double s = static_cast<double>(k) / (n - 1) - 0.5;
    offsets.push_back(FromSeconds(s * options_.exposure_time_s));
  }
  return offsets;
}

std::optional<RayHit> GroundRenderer::RayCast(const Eigen::Matrix3d& R_BN,
                                              const Eigen::Vector3d& p_NB,
                                              const Eigen::Vector2d& uv) const {
  bool converged = true;
  const Eigen::Vector3d ray_C = camera_.Unproject(uv, &converged);
  if (!converged || !ray_C.allFinite()) return std::nullopt;
  const Eigen::Matrix3d R_CN = CameraAttitude(camera_, R_BN);  // math.md §1.3
  const Eigen::Vector3d c_N = CameraCentre(camera_, R_BN, p_NB);
  const Eigen::Vector3d d_N = R_CN.transpose() * ray_C;
  return world_.Intersect(c_N, d_N, options_.max_range_m / d_N.norm());
}

void GroundRenderer::Accumulate(const BodyPose& pose, float weight, cv::Mat& acc) const {
  const int w = camera_.options().width;
  const int h = camera_.options().height;
  const Eigen::Matrix3d R_NC = CameraAttitude(camera_, pose.R_BN).transpose();
  const Eigen::Vector3d c = CameraCentre(camera_, pose.R_BN, pose.p_NB);
  const bool flat_ground = world_.flat() && !world_.has_city();
  const float sky = static_cast<float>(options_.sky_intensity);
  const double max_range = options_.max_range_m;
  const double max_range_sq = max_range * max_range;
  const double footprint_scale_sq = options_.footprint_scale * options_.footprint_scale;

  // Rays of three consecutive rows in N: the differentials between neighbours give each pixel's
  // footprint without storing them.
  std::vector<Eigen::Vector3d> prev(static_cast<std::size_t>(w));
  std::vector<Eigen::Vector3d> cur(static_cast<std::size_t>(w));
  std::vector<Eigen::Vector3d> next(static_cast<std::size_t>(w));
  auto rotate_row = [&](int v, std::vector<Eigen::Vector3d>& out) {
    const Eigen::Vector3d* src =
        &rays_C_[static_cast<std::size_t>(v) * static_cast<std::size_t>(w)];
    for (int u = 0; u < w; ++u) out[static_cast<std::size_t>(u)] = R_NC * src[u];
  };
  rotate_row(0, cur);
  if (h > 1) rotate_row(1, next);
  for (int v = 0; v < h; ++v) {
    float* out = acc.ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      const auto iu = static_cast<std::size_t>(u);
      const Eigen::Vector3d& d = cur[iu];
      if (!d.allFinite()) {
        out[u] += weight * sky;
        continue;
      }
      // Forward differences, backward at the last column / row; a NaN neighbour (failed
      // undistortion) falls back to the other side.
      Eigen::Vector3d dd_u =
          u + 1 < w ? Eigen::Vector3d(cur[iu + 1] - d) : Eigen::Vector3d(d - cur[iu - 1]);
      if (!dd_u.allFinite() && u > 0) dd_u = d - cur[iu - 1];
      Eigen::Vector3d dd_v =
          v + 1 < h ? Eigen::Vector3d(next[iu] - d) : Eigen::Vector3d(d - prev[iu]);
      if (!dd_v.allFinite() && v > 0) dd_v = d - prev[iu];
      if (flat_ground) {
        // Fast path: the plane z_N = 0, where the differentials have no z component.
        const double t = -c.z() / d.z();
        if (!(t > 0.0) || t * t * d.squaredNorm() > max_range_sq) {
          out[u] += weight * sky;
          continue;
        }
        const double x = c.x() + t * d.x();
        const double y = c.y() + t * d.y();
        const double su = dd_u.z() / d.z();
        const double sv = dd_v.z() / d.z();
        const double du_x = dd_u.x() - d.x() * su;
        const double du_y = dd_u.y() - d.y() * su;
        const double dv_x = dd_v.x() - d.x() * sv;
        const double dv_y = dd_v.y() - d.y() * sv;
        const double fp_sq = t * t * std::max(du_x * du_x + du_y * du_y, dv_x * dv_x + dv_y * dv_y);
        out[u] += weight * texture_->SampleFootprintSq(x, y, footprint_scale_sq * fp_sq);
        continue;
      }
      const std::optional<RayHit> hit = world_.Intersect(c, d, max_range / d.norm());
      if (!hit) {
        out[u] += weight * sky;
        continue;
      }
      const double fp = Footprint(hit->t, d, hit->n_N, dd_u, dd_v);
      out[u] += weight * world_.Shade(*hit, *texture_,
                                      std::isfinite(fp) ? options_.footprint_scale * fp : 1e6);
    }
    std::swap(prev, cur);
    std::swap(cur, next);
    if (v + 2 < h) rotate_row(v + 2, next);
  }
}

cv::Mat GroundRenderer::Render(const Eigen::Matrix3d& R_BN, const Eigen::Vector3d& p_NB) const {
  cv::Mat acc = cv::Mat::zeros(camera_.options().height, camera_.options().width, CV_32F);
  Accumulate(BodyPose{R_BN, p_NB}, 1.0f, acc);
  cv::Mat image;
  acc.convertTo(image, CV_8U);  // rounds and saturates
  return image;
}

cv::Mat GroundRenderer::RenderSensor(TimeNs t_ns, const std::vector<BodyPose>& poses) const {
  VIGIL_CHECK(!poses.empty(), "RenderSensor needs at least one pose");
  cv::Mat acc = cv::Mat::zeros(camera_.options().height, camera_.options().width, CV_32F);
  const float weight = static_cast<float>(Gain(t_ns) / static_cast<double>(poses.size()));
  for (const BodyPose& pose : poses) Accumulate(pose, weight, acc);
  if (options_.sensor_noise_sigma > 0.0) {
    cv::Mat noise(acc.size(), CV_32F);
    cv::RNG rng(Mix64(options_.seed ^ Mix64(static_cast<std::uint64_t>(t_ns))));
    rng.fill(noise, cv::RNG::NORMAL, 0.0, options_.sensor_noise_sigma);
    acc += noise;
  }
  cv::Mat image;
  acc.convertTo(image, CV_8U);
  return image;
}

}  // namespace vigil
