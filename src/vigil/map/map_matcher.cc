#include "vigil/map/map_matcher.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "vigil/core/error.h"
#include "vigil/estimator/map_update.h"

namespace vigil {
namespace {

using Eigen::Matrix2d;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kMinTemplatePx = 16;
// Half side of a refinement pass's search, texels: the residual parallax of pass 0 is a share of
// the prior's error, a texel or two.
constexpr int kRefineSearchPx = 4;
// Horizontal step of the occlusion check along a line of sight, m (half a 10 m model cell).
constexpr double kOcclusionStep_m = 5.0;
constexpr int kMaxPatchPx = 4096;

MapMatch Refused(MapMatch m, MapRefusal why) {
  m.refusal = why;
  return m;
}

// Mean and standard deviation of the finite values; the count of finite values.
int FiniteStats(const cv::Mat& a, double* mean, double* stddev) {
  double s = 0.0, s2 = 0.0;
  int n = 0;
  for (int r = 0; r < a.rows; ++r) {
    const float* p = a.ptr<float>(r);
    for (int c = 0; c < a.cols; ++c) {
      if (std::isfinite(p[c])) s += p[c], s2 += double(p[c]) * p[c], ++n;
    }
  }
  *mean = n ? s / n : 0.0;
  *stddev = n ? std::sqrt(std::max(s2 / n - *mean * *mean, 0.0)) : 0.0;
  return n;
}

// Gradient magnitude (Sobel, 3×3, scaled to grey levels per texel).
cv::Mat GradientMagnitude(const cv::Mat& a) {
  cv::Mat gx, gy, mag;
  cv::Sobel(a, gx, CV_32F, 1, 0, 3, 0.125, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(a, gy, CV_32F, 0, 1, 3, 0.125, 0.0, cv::BORDER_REPLICATE);
  cv::magnitude(gx, gy, mag);
  return mag;
}

}  // namespace

const char* ToString(MapRefusal refusal) {
  switch (refusal) {
    case MapRefusal::kNone:
      return "";
    case MapRefusal::kBadImage:
      return "bad_image";
    case MapRefusal::kBadPrior:
      return "bad_prior";
    case MapRefusal::kNoGround:
      return "no_ground";
    case MapRefusal::kTooHigh:
      return "template_too_small";
    case MapRefusal::kOffImage:
      return "template_off_image";
    case MapRefusal::kBlankImage:
      return "blank_image";
    case MapRefusal::kOffMap:
      return "off_map";
    case MapRefusal::kBlankMap:
      return "blank_map";
    case MapRefusal::kWeakPeak:
      return "weak_peak";
    case MapRefusal::kEdgePeak:
      return "peak_at_search_edge";
    case MapRefusal::kAmbiguous:
      return "ambiguous";
    case MapRefusal::kFlatPeak:
      return "flat_peak";
    case MapRefusal::kOccluded:
      return "occluded";
  }
  return "?";
}

MapMatcher::MapMatcher(const MapMatcherOptions& options, const Camera& camera,
                       std::shared_ptr<const MapSource> map)
    : options_(options), camera_(camera), map_(std::move(map)) {
  options_.Validate("map.matcher");
  if (!map_) throw InputError("map.matcher: no map");
}

MapMatch MapMatcher::Match(const cv::Mat& image_in, TimeNs t_ns,
                           const EstimateSample& prior) const {
  const MapMatcherOptions& o = options_;
  const CameraOptions& co = camera_.options();
  MapMatch out;
  if (image_in.empty() || image_in.channels() != 1 || image_in.cols != co.width ||
      image_in.rows != co.height) {
    return Refused(out, MapRefusal::kBadImage);
  }
  cv::Mat image;
  image_in.convertTo(image, CV_32F);
  if (!cv::checkRange(image)) return Refused(out, MapRefusal::kBadImage);  // NaN or infinite
  if (!prior.p_NB.allFinite() || !prior.q_BN.coeffs().allFinite() || !prior.P_p.allFinite() ||
      !prior.P_theta.allFinite()) {
    return Refused(out, MapRefusal::kBadPrior);
  }

  // ---- the ground point of the image centre's line of sight, from the prior -------------------
  NominalState x;
  x.t_ns = prior.t_ns;
  x.p_NB = prior.p_NB;
  x.q_BN = prior.q_BN;
  const Matrix3d R_BN = prior.q_BN.toRotationMatrix();
  const Vector2d uv_c(0.5 * (co.width - 1), 0.5 * (co.height - 1));
  const Vector3d ray_C = camera_.Unproject(uv_c);
  MapFix fix;
  fix.t_ns = t_ns;
  fix.ray_B = camera_.R_CB().transpose() * ray_C;
  fix.p_BC = camera_.p_BC();
  const double m = o.m_per_px;
  Matrix2d J;  // (x north, y east) per (column, row) at m per texel, m
  J << 0.0, -m, m, 0.0;

  // Over relief, an image orthorectified through a displaced position is warped by parallax, so
  // the peak of pass 0 is biased by a share of the prior's error; each refinement pass
  // orthorectifies again through the position that pass 0 found and searches a few texels around.
  int T = 0, R_fine = 0;
  double h = kNaN, rho1 = 0.0;
  Vector2d g0, ground_xy, centre;
  Matrix2d A;  // −Hessian of the correlation in (column, row), px⁻²
  for (int pass = 0; pass <= o.refine_passes; ++pass) {
    // ---- the ground point of the image centre's line of sight through x ------------------------
    h = map_->GroundHeight(x.p_NB.x(), x.p_NB.y());
    // The ground height where the line of sight lands: three fixed-point steps from the height
    // below the aircraft.
    constexpr int kHeightSteps = 3;
    std::optional<MapFixPrediction> pred;
    for (int it = 0;; ++it) {
      if (!std::isfinite(h)) return Refused(out, MapRefusal::kNoGround);
      fix.ground_N.z() = -h;
      pred = PredictMapFix(x, fix);
      if (!pred) return Refused(out, MapRefusal::kNoGround);
      if (it == kHeightSteps) break;
      h = map_->GroundHeight(pred->g_xy.x(), pred->g_xy.y());
    }
    g0 = pred->g_xy;
    if (pass == 0) out.predicted_xy = g0;

    // ---- sizes: template from the footprint, search from the prior's uncertainty ------------
    const double gsd = pred->range_scale / std::max(co.fx, co.fy);  // depth / f at the centre
    int R = 0;
    if (pass == 0) {
      T = std::min(o.max_template_px,
                   static_cast<int>(
                       std::floor(o.template_fraction * std::min(co.width, co.height) * gsd / m)));
      out.template_px = T;
      if (T < kMinTemplatePx) return Refused(out, MapRefusal::kTooHigh);
      const Matrix2d S_g = pred->H_p * prior.P_p * pred->H_p.transpose() +
                           pred->H_theta * prior.P_theta * pred->H_theta.transpose();
      const double sigma_max = std::sqrt(
          std::max(Eigen::SelfAdjointEigenSolver<Matrix2d>(S_g).eigenvalues().maxCoeff(), 0.0));
      const double half_m = std::clamp(o.search_sigma * sigma_max, o.min_search_m, o.max_search_m);
      out.search_half_m = half_m;
      if (!std::isfinite(half_m)) return Refused(out, MapRefusal::kBadPrior);
      // At most kMaxPatchPx texels a side: a wider area is searched as far as that reaches (a
      // truth beyond it shows as a peak at the edge, refused).
      R = std::min(static_cast<int>(std::ceil(half_m / m)), (kMaxPatchPx - T) / 2);
    }

    // ---- orthorectify: the image at the template's ground points, through the pose x --------
    int level = 0;
    cv::Mat pyr = image;
    while (m / (gsd * std::pow(2.0, level)) >= 2.0 && level < 4) {
      cv::pyrDown(pyr, pyr);
      ++level;
    }
    const double scale = std::pow(0.5, level);
    cv::Mat mx(T, T, CV_32F), my(T, T, CV_32F);
    const double t0 = 0.5 * (T - 1);
    for (int r = 0; r < T; ++r) {
      for (int c = 0; c < T; ++c) {
        const double qx = g0.x() + (t0 - r) * m, qy = g0.y() + (c - t0) * m;
        double hq = map_->GroundHeight(qx, qy);
        if (!std::isfinite(hq)) hq = h;
        const Vector3d p_C = CameraFramePoint(camera_, R_BN, x.p_NB, Vector3d(qx, qy, -hq));
        const std::optional<Vector2d> uv = camera_.Project(p_C);
        if (!uv || !camera_.InImage(*uv, 1.0)) {
          mx.at<float>(r, c) = my.at<float>(r, c) = -1e6f;
          continue;
        }
        // cv::pyrDown keeps the even pixels: pixel 2i of a level is pixel i of the next.
        mx.at<float>(r, c) = static_cast<float>(uv->x() * scale);
        my.at<float>(r, c) = static_cast<float>(uv->y() * scale);
      }
    }
    cv::Mat tmpl;
    cv::remap(pyr, tmpl, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(kNaNf));
    double t_mean = 0.0, t_std = 0.0;
    if (FiniteStats(tmpl, &t_mean, &t_std) < T * T) return Refused(out, MapRefusal::kOffImage);
    if (t_std < o.min_template_std) return Refused(out, MapRefusal::kBlankImage);
    if (o.max_occluded < 1.0 && map_->has_relief()) {
      // Ground the terrain hides shows the terrain in front of it instead, which no map has
      // there: the line of sight from each 2×2 block's ground point to the camera, sampled every
      // kOcclusionStep_m horizontally, must stay above the map's ground.
      const Vector3d cam = CameraCentre(camera_, R_BN, x.p_NB);
      int hidden = 0, blocks = 0;
      for (int r = 0; r < T; r += 2) {
        for (int c = 0; c < T; c += 2) {
          const double qx = g0.x() + (t0 - r) * m, qy = g0.y() + (c - t0) * m;
          double hq = map_->GroundHeight(qx, qy);
          if (!std::isfinite(hq)) hq = h;
          const Vector3d q(qx, qy, -hq);
          const Vector3d to_cam = cam - q;
          const int K = std::clamp(
              static_cast<int>(std::ceil(to_cam.head<2>().norm() / kOcclusionStep_m)), 1, 64);
          bool seen = true;
          for (int k = 1; k < K && seen; ++k) {
            const Vector3d p = q + (static_cast<double>(k) / K) * to_cam;
            const double hp = map_->GroundHeight(p.x(), p.y());
            seen = !(std::isfinite(hp) && -p.z() < hp);
          }
          ++blocks;
          if (seen) continue;
          ++hidden;
          for (int i = r; i < std::min(r + 2, T); ++i) {
            for (int j = c; j < std::min(c + 2, T); ++j)
              tmpl.at<float>(i, j) = static_cast<float>(t_mean);
          }
        }
      }
      if (hidden > o.max_occluded * blocks) return Refused(out, MapRefusal::kOccluded);
    }

    // ---- search: a coarse pass first when the area is wide, then the full resolution --------
    centre = g0;  // where the full-resolution search is centred, m
    bool coarse_done = false;
    if (pass == 0 && R > o.coarse_above_px) {
      const int k = o.coarse_factor;
      const int Tc = T / k;
      if (Tc >= 8) {
        cv::Mat tmpl_c;
        cv::resize(tmpl, tmpl_c, cv::Size(Tc, Tc), 0.0, 0.0, cv::INTER_AREA);
        const int Rc = static_cast<int>(std::ceil(out.search_half_m / (m * k)));
        const Search coarse = SearchMap(tmpl_c, g0, Rc, m * k);
        if (coarse.refusal != MapRefusal::kNone) {
          out.peak = coarse.peak;
          out.second_peak = coarse.second_peak;
          return Refused(out, coarse.refusal);
        }
        centre = g0 + k * J * Vector2d(coarse.at.x - Rc, coarse.at.y - Rc);
        coarse_done = true;
      }
    }
    R_fine = pass > 0 ? kRefineSearchPx : coarse_done ? 2 * o.coarse_factor : R;
    const Search fine = SearchMap(tmpl, centre, R_fine, m);
    out.peak = fine.peak;
    out.second_peak = fine.second_peak;
    if (fine.refusal != MapRefusal::kNone) return Refused(out, fine.refusal);
    const cv::Point at = fine.at;
    rho1 = fine.peak;
    auto s = [&](int dx, int dy) {
      return static_cast<double>(fine.score.at<float>(at.y + dy, at.x + dx));
    };
    const double gx = 0.5 * (s(1, 0) - s(-1, 0)), gy = 0.5 * (s(0, 1) - s(0, -1));
    const double dxx = s(1, 0) - 2.0 * s(0, 0) + s(-1, 0);
    const double dyy = s(0, 1) - 2.0 * s(0, 0) + s(0, -1);
    const double dxy = 0.25 * (s(1, 1) - s(1, -1) - s(-1, 1) + s(-1, -1));
    A << -dxx, -dxy, -dxy, -dyy;
    if (!(A(0, 0) > 0.0) || !(A.determinant() > 0.0)) return Refused(out, MapRefusal::kFlatPeak);
    Vector2d d_uv = A.inverse() * Vector2d(gx, gy);  // sub-pixel: the quadratic's maximum
    d_uv = d_uv.cwiseMax(-1.0).cwiseMin(1.0);
    // Columns east, rows south, from the centre of the search.
    const Vector2d offset_uv(at.x - R_fine + d_uv.x(), at.y - R_fine + d_uv.y());
    ground_xy = centre + J * offset_uv;
    // The next pass looks through the position that explains the match (the ground point moves
    // with the camera for a fixed attitude).
    x.p_NB.head<2>() += ground_xy - g0;
  }

  // ---- the fix --------------------------------------------------------------------------------
  const double n = static_cast<double>(T) * T;
  const Matrix2d S_uv =
      o.sigma_scale * o.sigma_scale * 2.0 * std::max(1.0 - rho1, 1e-3) / n * A.inverse();
  fix.R_xy = J * S_uv * J.transpose() + o.sigma_floor_m * o.sigma_floor_m * Matrix2d::Identity();
  fix.R_xy = 0.5 * (fix.R_xy + fix.R_xy.transpose()).eval();
  double h_fix = map_->GroundHeight(ground_xy.x(), ground_xy.y());
  if (!std::isfinite(h_fix)) h_fix = h;
  fix.ground_N = Vector3d(ground_xy.x(), ground_xy.y(), -h_fix);
  // The slope of the map's ground there, by central differences over a texel (0 where the map
  // has no heights around it): the filter meets its tangent plane (estimator/map_update.h).
  const double hxp = map_->GroundHeight(ground_xy.x() + m, ground_xy.y());
  const double hxm = map_->GroundHeight(ground_xy.x() - m, ground_xy.y());
  const double hyp = map_->GroundHeight(ground_xy.x(), ground_xy.y() + m);
  const double hym = map_->GroundHeight(ground_xy.x(), ground_xy.y() - m);
  const Vector2d slope((hxp - hxm) / (2.0 * m), (hyp - hym) / (2.0 * m));
  fix.ground_slope = slope.allFinite() ? slope : Vector2d::Zero();
  fix.ground_height_sigma_m = map_->ground_height_sigma_m();
  fix.georeference_sigma_m = map_->georeference_sigma_m();
  fix.georeference_correlation_m = map_->georeference_correlation_m();
  fix.score = rho1;
  out.fix = fix;
  return out;
}

MapMatcher::Search MapMatcher::SearchMap(const cv::Mat& tmpl, const Eigen::Vector2d& centre, int R,
                                         double m) const {
  const MapMatcherOptions& o = options_;
  Search out;
  const int T = tmpl.rows;
  const int S = T + 2 * R;
  cv::Mat patch = map_->Patch(centre, S, S, m);
  double p_mean = 0.0, p_std = 0.0;
  const int valid = FiniteStats(patch, &p_mean, &p_std);
  if (valid < o.min_map_valid * S * S) {
    out.refusal = MapRefusal::kOffMap;
    return out;
  }
  if (p_std < o.min_template_std) {
    out.refusal = MapRefusal::kBlankMap;
    return out;
  }
  if (valid < S * S) {
    cv::Mat bad = patch != patch;  // NaN
    patch.setTo(p_mean, bad);
  }
  if (o.gradient) patch = GradientMagnitude(patch);
  const cv::Mat t = o.gradient ? GradientMagnitude(tmpl) : tmpl;
  cv::matchTemplate(patch, t, out.score, cv::TM_CCOEFF_NORMED);
  cv::minMaxLoc(out.score, nullptr, &out.peak, nullptr, &out.at);
  if (!(out.peak >= o.min_peak)) {
    out.refusal = MapRefusal::kWeakPeak;
    return out;
  }
  if (out.at.x <= 0 || out.at.y <= 0 || out.at.x >= out.score.cols - 1 ||
      out.at.y >= out.score.rows - 1) {
    out.refusal = MapRefusal::kEdgePeak;
    return out;
  }
  cv::Mat away = out.score.clone();
  cv::circle(away, out.at, std::max(3, T / 10), cv::Scalar(-1.0), cv::FILLED);
  out.second_peak = -1.0;
  cv::minMaxLoc(away, nullptr, &out.second_peak);
  if (out.second_peak > o.max_peak_ratio * out.peak) out.refusal = MapRefusal::kAmbiguous;
  return out;
}

}  // namespace vigil
