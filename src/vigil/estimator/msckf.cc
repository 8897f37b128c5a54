#include "vigil/estimator/msckf.h"

#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <limits>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/time.h"
#include "vigil/triangulation/lost.h"

namespace vigil {

using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

namespace {

int CloneIndex(const std::deque<PoseClone>& clones, TimeNs t_ns) {
  for (int j = 0; j < static_cast<int>(clones.size()); ++j) {
    if (clones[j].t_ns == t_ns) return j;
  }
  return -1;
}

}  // namespace

ProjectedFeature ProjectFeature(const Estimator& est, const Camera& camera,
                                const std::vector<int>& clone_indices,
                                const std::vector<Vector2d>& xn, const Vector3d& p_NF,
                                double sigma_n) {
  const int M = static_cast<int>(clone_indices.size());
  const int n = I::Size(est.num_clones());
  MatrixXd H_x = MatrixXd::Zero(2 * M, n);
  MatrixXd H_f(2 * M, 3);
  VectorXd r(2 * M);
  for (int i = 0; i < M; ++i) {
    const PoseClone& c = est.clones()[clone_indices[i]];
    CameraPointJacobians J;
    const Vector3d p_C = CameraFramePoint(camera, c.q_BN.toRotationMatrix(), c.p_NB, p_NF, &J);
    // Normalised projection (x/z, y/z) and its Jacobian (math.md 4.2 with f = 1).
    const double iz = 1.0 / p_C.z();
    Eigen::Matrix<double, 2, 3> J_pi;
    J_pi << iz, 0.0, -p_C.x() * iz * iz, 0.0, iz, -p_C.y() * iz * iz;
    r.segment<2>(2 * i) = xn[i] - Vector2d(p_C.x() * iz, p_C.y() * iz);
    const int o = I::Clone(clone_indices[i]);
    H_x.block<2, 3>(2 * i, o + I::kCloneP) = J_pi * J.J_pCF_dp;        // math.md (4.4)
    H_x.block<2, 3>(2 * i, o + I::kCloneTheta) = J_pi * J.J_pCF_dtheta;
    H_f.block<2, 3>(2 * i, 0) = J_pi * J.J_pCF_pNF;
  }
  // Left nullspace of H_f: apply Qᵀ of its QR and drop the first 3 rows (math.md §6.4).
  const Eigen::HouseholderQR<MatrixXd> qr(H_f);
  const MatrixXd Qt = qr.householderQ().transpose();
  ProjectedFeature out;
  out.dof = 2 * M - 3;
  out.H_o = (Qt * H_x).bottomRows(out.dof);
  out.r_o = (Qt * r).tail(out.dof);
  (void)sigma_n;
  return out;
}

MsckfUpdater::MsckfUpdater(const VisualOptions& options, const Camera& camera,
                           double pixel_sigma_px)
    : options_(options), camera_(camera), sigma_n_(pixel_sigma_px / camera.fx()) {
  options_.Validate("estimator.visual");
  if (!(pixel_sigma_px > 0.0)) {
    throw InputError("pixel sigma must be > 0, got " + std::to_string(pixel_sigma_px));
  }
}

void MsckfUpdater::DropClone(Estimator& est, int j) {
  const TimeNs t = est.clones()[j].t_ns;
  for (auto& [id, track] : tracks_) {
    std::erase_if(track.obs, [t](const auto& o) { return o.first == t; });
  }
  est.MarginalizeClone(j);
}

std::vector<UpdateReport> MsckfUpdater::ProcessFrame(Estimator& est, const CameraFrame& frame) {
  const auto t_frame = std::chrono::steady_clock::now();
  ++stats_.frames;
  std::vector<UpdateReport> reports;
  for (const FeatureObservation& f : frame.features) {
    if (!f.xn.allFinite()) continue;
    tracks_[f.id].last_seen_ns = frame.t_ns;
  }
  const bool keyframe = est.num_clones() == 0 ||
                        (est.state().p_NB - last_clone_p_).norm() >= options_.keyframe_distance_m;
  if (!keyframe) {
    // Tracks that ended since the last keyframe are processed at the next keyframe; drop tracks
    // that ended without enough clones so the map does not grow.
    stats_.frame_ms.push_back(MsSince(t_frame));
    return reports;
  }
  ++stats_.keyframes;
  est.AugmentClone();
  last_clone_p_ = est.state().p_NB;
  const TimeNs t_clone = est.clones().back().t_ns;
  for (const FeatureObservation& f : frame.features) {
    if (f.xn.allFinite()) tracks_[f.id].obs.emplace_back(t_clone, f.xn);
  }

  // Features to use now: tracks that ended, and tracks seen by the clone that is about to leave.
  const bool window_full = est.num_clones() > est.options().max_clones;
  const TimeNs t_oldest = est.clones().front().t_ns;
  std::vector<std::uint64_t> candidates;
  for (auto& [id, track] : tracks_) {
    const bool ended = track.last_seen_ns < frame.t_ns;
    const bool loses_oldest =
        window_full && !track.obs.empty() && track.obs.front().first == t_oldest;
    if (ended || loses_oldest) candidates.push_back(id);
  }
  std::sort(candidates.begin(), candidates.end());

  const auto t_tri = std::chrono::steady_clock::now();
  const MatrixXd P = est.Covariance();
  std::vector<ProjectedFeature> accepted;
  int rows = 0;
  const double sigma2 = sigma_n_ * sigma_n_;
  for (const std::uint64_t id : candidates) {
    Track& track = tracks_[id];
    const bool ended = track.last_seen_ns < frame.t_ns;
    std::vector<int> idx;
    std::vector<Vector2d> xn;
    std::vector<LostView> views;
    for (const auto& [t, z] : track.obs) {
      const int j = CloneIndex(est.clones(), t);
      if (j < 0) continue;
      const PoseClone& c = est.clones()[j];
      const Eigen::Matrix3d R_BN = c.q_BN.toRotationMatrix();
      idx.push_back(j);
      xn.push_back(z);
      views.push_back({CameraCentre(camera_, R_BN, c.p_NB), CameraAttitude(camera_, R_BN), z,
                       sigma_n_});
    }
    // A used track's measurements are consumed (each pixel is used once, math.md §6.2 B).
    track.obs.clear();
    if (ended) tracks_.erase(id);
    if (static_cast<int>(idx.size()) < options_.min_clones_per_feature) {
      ++stats_.features_too_short;
      continue;
    }
    if (static_cast<int>(accepted.size()) >= options_.max_features_per_update) continue;
    const LostResult tri = TriangulateLost(views, options_.lost);
    if (!tri.ok()) {
      ++stats_.features_rejected_triangulation;
      ++stats_.triangulation_rejections[ToString(tri.status)];
      continue;
    }
    ProjectedFeature pf = ProjectFeature(est, camera_, idx, xn, tri.p_N, sigma_n_);
    // Gate (math.md §6.4): r_oᵀ (H_o P H_oᵀ + σ² I)⁻¹ r_o < χ²_{2M−3}(p).
    MatrixXd S = pf.H_o * P * pf.H_o.transpose();
    S.diagonal().array() += sigma2;
    pf.nis = pf.r_o.dot(S.ldlt().solve(pf.r_o));
    if (!(pf.nis < ChiSquareQuantile(options_.gate_probability, pf.dof))) {
      ++stats_.features_rejected_gate;
      continue;
    }
    rows += pf.dof;
    accepted.push_back(std::move(pf));
  }
  stats_.triangulation_ms_total += MsSince(t_tri);

  if (!accepted.empty()) {
    const auto t_upd = std::chrono::steady_clock::now();
    const int n = I::Size(est.num_clones());
    MatrixXd H(rows, n);
    VectorXd r(rows);
    int row = 0;
    for (const ProjectedFeature& pf : accepted) {
      H.middleRows(row, pf.dof) = pf.H_o;
      r.segment(row, pf.dof) = pf.r_o;
      row += pf.dof;
    }
    // QR compression when there are more rows than states (math.md §6.4); R stays σ² I.
    if (rows > n) {
      Eigen::HouseholderQR<MatrixXd> qr(H);
      const MatrixXd Qt = qr.householderQ().transpose();
      const MatrixXd R_full = qr.matrixQR().triangularView<Eigen::Upper>();
      H = R_full.topRows(n);
      r = (Qt * r).head(n).eval();
    }
    const int m = static_cast<int>(r.size());
    reports.push_back(est.Update(H, r, sigma2 * MatrixXd::Identity(m, m),
                                 std::numeric_limits<double>::infinity(),
                                 MeasurementKind::kCamera));
    stats_.features_used += static_cast<int>(accepted.size());
    ++stats_.updates;
    stats_.update_ms_total += MsSince(t_upd);
  }
  while (est.num_clones() > est.options().max_clones) DropClone(est, 0);
  stats_.frame_ms.push_back(MsSince(t_frame));
  return reports;
}

}  // namespace vigil
