#include "vigil/map/texture_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "vigil/core/error.h"
#include "vigil/core/units.h"
#include "vigil/render/noise.h"

namespace vigil {
namespace {

// Standard normal from a hash (Box–Muller on two uniforms).
double HashNormal(std::uint64_t h) {
  const double u1 = std::max(HashUnit(h), 1e-300);
  const double u2 = HashUnit(Mix64(h));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

}  // namespace

TextureMap::TextureMap(std::shared_ptr<const GroundTexture> texture, const World* world,
                       const MapDegradationOptions* degradation, double height_sigma_m)
    : texture_(std::move(texture)), world_(world), height_sigma_m_(height_sigma_m) {
  if (!texture_) throw InputError("map: no texture");
  if (degradation) {
    degradation->Validate("map.degradation");
    degraded_ = true;
    d_ = *degradation;
    season_ = ValueNoise2(Mix64(d_.seed ^ 0x5ea5ULL), d_.seasonal_wavelength_m, 3, 0.5);
    warp_x_ = ValueNoise2(Mix64(d_.seed ^ 0x3a7fULL), d_.warp_wavelength_m, 2, 0.5);
    warp_y_ = ValueNoise2(Mix64(d_.seed ^ 0x3a80ULL), d_.warp_wavelength_m, 2, 0.5);
    // The warp's RMS per axis over 40 wavelengths square: what a map states as its accuracy.
    double sq = 0.0;
    int n = 0;
    const double step = 0.2 * d_.warp_wavelength_m;
    for (int i = -100; i < 100; ++i) {
      for (int j = -100; j < 100; ++j, n += 2) {
        const double wx = warp_x_(i * step, j * step), wy = warp_y_(i * step, j * step);
        sq += wx * wx + wy * wy;
      }
    }
    georeference_sigma_m_ = d_.warp_m * std::sqrt(sq / n);
  }
}

double TextureMap::georeference_correlation_m() const {
  return degraded_ ? d_.warp_wavelength_m : 500.0;
}

double TextureMap::m_per_px() const {
  return degraded_ ? std::max(d_.resolution_m, texture_->m_per_px()) : texture_->m_per_px();
}

std::string TextureMap::description() const {
  return "texture: " + texture_->source() + (degraded_ ? " (degraded)" : " (identical)");
}

double TextureMap::GroundHeight(double x_N, double y_N) const {
  return world_ ? world_->GroundHeight(x_N, y_N) : 0.0;
}

bool TextureMap::has_relief() const { return world_ != nullptr && !world_->flat(); }

float TextureMap::DegradedTexel(std::int64_t i, std::int64_t j) const {
  const double r = d_.resolution_m;
  const double x = static_cast<double>(i) * r, y = static_cast<double>(j) * r;
  double v =
      texture_->Sample(x + d_.warp_m * warp_x_(x, y), y + d_.warp_m * warp_y_(x, y), r) / 255.0;
  v = d_.gain * std::pow(std::clamp(v, 0.0, 1.0), d_.gamma);
  v *= 1.0 + d_.seasonal_amplitude * season_(x, y);
  v = 255.0 * v + d_.offset;
  // Changed and shadowed cells.
  const auto ci = static_cast<std::int64_t>(std::floor(x / d_.changed_size_m));
  const auto cj = static_cast<std::int64_t>(std::floor(y / d_.changed_size_m));
  const std::uint64_t hc = HashLattice(d_.seed, ci, cj, 1);
  const double u = HashUnit(hc);
  if (u < d_.changed_fraction) {
    v = 40.0 + 180.0 * HashUnit(Mix64(hc));  // a flat new surface
  } else if (u < d_.changed_fraction + d_.shadow_fraction) {
    v *= d_.shadow_depth;
  }
  v += d_.noise_sigma * HashNormal(HashLattice(d_.seed, i, j, 2));
  return static_cast<float>(std::clamp(v, 0.0, 255.0));
}

cv::Mat TextureMap::Patch(const Eigen::Vector2d& c, int rows, int cols, double m) const {
  cv::Mat out(rows, cols, CV_32F);
  const double r0 = 0.5 * (rows - 1), c0 = 0.5 * (cols - 1);
  if (!degraded_) {
    for (int r = 0; r < rows; ++r) {
      float* row = out.ptr<float>(r);
      const double x = c.x() + (r0 - r) * m;
      for (int k = 0; k < cols; ++k) {
        row[k] = texture_->Sample(x, c.y() + (k - c0) * m, m);
      }
    }
    return out;
  }
  // The degraded grid over the patch plus a blur margin, blurred, then resampled.
  const double res = d_.resolution_m;
  const double sigma_px = std::hypot(d_.blur_m, m > res ? 0.5 * m : 0.0) / res;
  const int margin = static_cast<int>(std::ceil(3.0 * sigma_px)) + 2;
  const double x_hi = c.x() + r0 * m, x_lo = c.x() - r0 * m;  // north and south edges
  const double y_lo = c.y() - c0 * m, y_hi = c.y() + c0 * m;
  const auto i_top = static_cast<std::int64_t>(std::ceil(x_hi / res)) + margin;  // grid row 0
  const auto i_bottom = static_cast<std::int64_t>(std::floor(x_lo / res)) - margin;
  const auto j_left = static_cast<std::int64_t>(std::floor(y_lo / res)) - margin;
  const auto j_right = static_cast<std::int64_t>(std::ceil(y_hi / res)) + margin;
  const int gr = static_cast<int>(i_top - i_bottom + 1),
            gc = static_cast<int>(j_right - j_left + 1);
  cv::Mat grid(gr, gc, CV_32F);
  for (int a = 0; a < gr; ++a) {
    float* row = grid.ptr<float>(a);
    for (int b = 0; b < gc; ++b) row[b] = DegradedTexel(i_top - a, j_left + b);
  }
  if (sigma_px > 0.05)
    cv::GaussianBlur(grid, grid, cv::Size(0, 0), sigma_px, sigma_px, cv::BORDER_REFLECT);
  cv::Mat mx(rows, cols, CV_32F), my(rows, cols, CV_32F);
  for (int r = 0; r < rows; ++r) {
    const double x = c.x() + (r0 - r) * m;
    for (int k = 0; k < cols; ++k) {
      const double y = c.y() + (k - c0) * m;
      mx.at<float>(r, k) = static_cast<float>(y / res - static_cast<double>(j_left));
      my.at<float>(r, k) = static_cast<float>(static_cast<double>(i_top) - x / res);
    }
  }
  cv::remap(grid, out, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  return out;
}

}  // namespace vigil
