#include "vigil/estimator/paper_update.h"

#include <chrono>
#include <limits>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/projection.h"
#include "vigil/core/time.h"

namespace vigil {

using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

PaperUpdater::PaperUpdater(const VisualOptions& options, const Camera& camera,
                           double pixel_sigma_px)
    : options_(options), camera_(camera), sigma_n_(pixel_sigma_px / camera.fx()) {
  options_.Validate("estimator.visual");
  if (!(pixel_sigma_px > 0.0)) {
    throw InputError("pixel sigma must be > 0, got " + std::to_string(pixel_sigma_px));
  }
}

std::vector<UpdateReport> PaperUpdater::ProcessFrame(Estimator& est, const CameraFrame& frame) {
  const auto t_frame = std::chrono::steady_clock::now();
  ++stats_.frames;
  std::vector<UpdateReport> reports;
  const int n = est.ErrorSize();
  const double sigma2 = sigma_n_ * sigma_n_;
  const double gate = ChiSquareQuantile(options_.gate_probability, 2);
  const MatrixXd P = est.Covariance();

  // Linearise every usable landmark at the current state (math.md 4.4 with the camera blocks).
  const auto t_tri = std::chrono::steady_clock::now();
  const Eigen::Matrix3d R_BN = est.state().R_BN();
  const Vector3d& p_NB = est.state().p_NB;
  std::vector<int> rows_of;
  MatrixXd H_all(2 * static_cast<int>(frame.features.size()), n);
  VectorXd r_all(H_all.rows());
  MatrixXd R_all = MatrixXd::Zero(H_all.rows(), H_all.rows());
  int rows = 0;
  for (const FeatureObservation& f : frame.features) {
    if (!f.xn.allFinite()) continue;
    auto it = landmarks_.find(f.id);
    if (it == landmarks_.end() || it->second.lost.num_views() < options_.paper_min_views) continue;
    const LostResult tri = it->second.lost.Estimate();
    if (!tri.ok()) {
      ++stats_.features_rejected_triangulation;
      ++stats_.triangulation_rejections[ToString(tri.status)];
      continue;
    }
    CameraPointJacobians J;
    const Vector3d p_C = CameraFramePoint(camera_, R_BN, p_NB, tri.p_N, &J);
    if (p_C.z() <= Camera::kMinDepth) {
      ++stats_.features_rejected_triangulation;
      continue;
    }
    const NormalisedProjection pi = ProjectNormalised(p_C);
    const Eigen::Matrix<double, 2, 3>& J_pi = pi.J;
    Eigen::Matrix<double, 2, Eigen::Dynamic> H = Eigen::MatrixXd::Zero(2, n);
    H.block<2, 3>(0, I::kP) = J_pi * J.J_pCF_dp;
    H.block<2, 3>(0, I::kTheta) = J_pi * J.J_pCF_dtheta;
    const Eigen::Matrix<double, 2, 3> H_f = J_pi * J.J_pCF_pNF;
    const Vector2d r = f.xn - pi.xn;
    // math.md §6.2 A: S = H P Hᵀ + H_f P_f H_fᵀ + σ² I.
    Eigen::Matrix2d R = H_f * tri.P * H_f.transpose();
    R.diagonal().array() += sigma2;
    const Eigen::Matrix2d S = H * P * H.transpose() + R;
    const double nis = r.dot(S.ldlt().solve(r));
    if (!(nis < gate)) {
      ++stats_.features_rejected_gate;
      continue;
    }
    H_all.middleRows<2>(rows) = H;
    r_all.segment<2>(rows) = r;
    R_all.block<2, 2>(rows, rows) = R;
    rows += 2;
    ++stats_.features_used;
  }
  stats_.triangulation_ms_total += MsSince(t_tri);
  if (rows > 0) {
    const auto t_upd = std::chrono::steady_clock::now();
    reports.push_back(
        est.Update(H_all.topRows(rows), r_all.head(rows), R_all.topLeftCorner(rows, rows),
                   std::numeric_limits<double>::infinity(), MeasurementKind::kCamera));
    ++stats_.updates;
    stats_.update_ms_total += MsSince(t_upd);
  }

  // Then the current observations join their landmarks (recursive LOST, math.md 5.4), from the
  // pose after the update.
  const Eigen::Matrix3d R_BN_post = est.state().R_BN();
  const LostView pose_view{CameraCentre(camera_, R_BN_post, est.state().p_NB),
                           CameraAttitude(camera_, R_BN_post), Vector2d::Zero(), sigma_n_};
  for (const FeatureObservation& f : frame.features) {
    if (!f.xn.allFinite()) continue;
    LostOptions lo = options_.lost;
    lo.reprojection_probability = options_.paper_reprojection_probability;
    auto it = landmarks_.try_emplace(f.id, lo).first;
    LostView v = pose_view;
    v.x_bar = f.xn;
    it->second.lost.AddView(v);
    it->second.last_seen_ns = frame.t_ns;
  }
  std::erase_if(landmarks_, [&](const auto& kv) { return kv.second.last_seen_ns < frame.t_ns; });
  stats_.frame_ms.Add(MsSince(t_frame));
  return reports;
}

}  // namespace vigil
