#include "vigil/map/rendered_map_fixes.h"

#include <chrono>
#include <cmath>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/estimator/map_update.h"
#include "vigil/map/texture_map.h"

namespace vigil {
namespace {

// A fix is wrong when eᵀS⁻¹e exceeds the χ²(2) quantile of 3σ in one dimension (0.9973).
constexpr double kWrongProbability = 0.9973;

double ElapsedMs(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

nlohmann::json ToJson(const MapFixStats& s) {
  nlohmann::json j;
  j["map"] = s.map;
  j["images"] = s.images;
  j["no_prior"] = s.no_prior;
  j["matched"] = s.matched;
  j["refused"] = s.refused;
  j["fused"] = s.fused;
  j["gated"] = s.gated;
  j["refused_by_filter"] = s.refused_by_filter;
  j["fused_wrong"] = s.fused_wrong;
  j["offered_wrong"] = s.offered_wrong;
  j["fused_error_rms_m"] = s.fused_error_rms_m;
  j["fix_nees_mean"] = s.fix_nees_mean;
  j["match_ms_mean"] = s.match_ms_mean;
  j["match_ms_max"] = s.match_ms_max;
  j["render_ms_mean"] = s.render_ms_mean;
  return j;
}

RenderedMapFixes::RenderedMapFixes(const Config& config) {
  const MapOptions& mo = config.map;
  mo.Validate("map");
  if (mo.source != MapSourceKind::kRenderTexture) {
    throw InputError(
        "map.source: a simulated flight is matched against its render texture (render_texture); "
        "geotiff maps need recorded images");
  }
  const Camera camera(config.sim.camera_sim.camera);
  auto texture = LoadGroundTexture(config.images.render.texture);
  renderer_ = std::make_unique<GroundRenderer>(config.images.render, camera, texture);
  auto map = std::make_shared<TextureMap>(texture, &renderer_->world(),
                                          mo.degraded ? &mo.degradation : nullptr,
                                          mo.degraded ? mo.elevation_sigma_m : 0.0);
  stats_.map = map->description();
  matcher_ = std::make_unique<MapMatcher>(mo.matcher, camera, std::move(map));
  period_ns_ = FromSeconds(1.0 / mo.matcher.rate_hz);
}

RenderedMapFixes::~RenderedMapFixes() = default;

void RenderedMapFixes::OnTruth(const TruthSample& truth) {
  if (next_ns_ >= 0 && truth.t_ns < next_ns_) return;
  // On the period's grid; after a gap in the truth, from its first sample (no burst of images).
  next_ns_ = next_ns_ < 0 ? truth.t_ns + period_ns_ : next_ns_ + period_ns_;
  if (next_ns_ <= truth.t_ns) next_ns_ = truth.t_ns + period_ns_;
  const auto t0 = std::chrono::steady_clock::now();
  BodyPose pose;
  pose.R_BN = truth.q_BN.toRotationMatrix();
  pose.p_NB = truth.p_NB;
  Pending p{truth.t_ns, renderer_->RenderSensor(truth.t_ns, {pose}), truth};
  render_ms_sum_ += ElapsedMs(t0);
  ++stats_.images;
  pending_.push_back(std::move(p));
}

std::vector<MapFix> RenderedMapFixes::Poll(TimeNs t_ns, const NavOutput* latest) {
  std::vector<MapFix> fixes;
  while (!pending_.empty() && pending_.front().t_ns <= t_ns) {
    Pending p = std::move(pending_.front());
    pending_.pop_front();
    if (!latest || latest->status == NavStatus::kDiverged) {
      ++stats_.no_prior;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const MapMatch m = matcher_->Match(p.image, p.t_ns, latest->estimate);
    const double ms = ElapsedMs(t0);
    match_ms_sum_ += ms;
    stats_.match_ms_max = std::max(stats_.match_ms_max, ms);
    if (!m.accepted()) {
      ++stats_.refused[ToString(m.refusal)];
      continue;
    }
    ++stats_.matched;
    // Evaluation: the fix against the ground point the true pose sees along the same ray.
    NominalState truth;
    truth.p_NB = p.truth.p_NB;
    truth.q_BN = p.truth.q_BN;
    double err = std::numeric_limits<double>::quiet_NaN(), nees = err;
    if (const auto g = PredictMapFix(truth, m.fix)) {
      const Eigen::Vector2d e = m.fix.ground_N.head<2>() - g->g_xy;
      err = e.norm();
      // Against all the error the fix states: the match's and the map's georeferencing.
      const double sb = m.fix.georeference_sigma_m;
      const Eigen::Matrix2d S = m.fix.R_xy + sb * sb * Eigen::Matrix2d::Identity();
      nees = e.dot(S.ldlt().solve(e));
    }
    if (std::isfinite(nees)) nees_sum_ += nees;
    const bool wrong = !(nees <= ChiSquareQuantile(kWrongProbability, 2.0));
    if (wrong) ++stats_.offered_wrong;
    offered_.push_back({m.fix.t_ns, err, wrong});
    fixes.push_back(m.fix);
  }
  return fixes;
}

void RenderedMapFixes::OnUpdate(const UpdateReport& report) {
  while (!offered_.empty() && offered_.front().t_ns < report.t_ns) offered_.pop_front();
  if (offered_.empty() || offered_.front().t_ns != report.t_ns) return;
  const Offered o = offered_.front();
  offered_.pop_front();
  if (!report.accepted) {
    ++(report.reason == "gate" ? stats_.gated : stats_.refused_by_filter);
    return;
  }
  ++stats_.fused;
  if (o.wrong) ++stats_.fused_wrong;
  if (std::isfinite(o.error_m)) fused_sq_sum_ += o.error_m * o.error_m;
}

MapFixStats RenderedMapFixes::stats() const {
  MapFixStats s = stats_;
  const double tried = static_cast<double>(s.images - s.no_prior);
  s.match_ms_mean = tried > 0 ? match_ms_sum_ / tried : 0.0;
  s.render_ms_mean = s.images > 0 ? render_ms_sum_ / s.images : 0.0;
  s.fix_nees_mean = s.matched > 0 ? nees_sum_ / s.matched : 0.0;
  s.fused_error_rms_m = s.fused > 0 ? std::sqrt(fused_sq_sum_ / s.fused) : 0.0;
  return s;
}

}  // namespace vigil
