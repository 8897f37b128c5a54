#include "vigil/estimator/msckf.h"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <chrono>
#include <limits>
#include <optional>
#include <unordered_set>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/projection.h"
#include "vigil/core/stats.h"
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

/// The error-state columns of the clones `clone_indices` (δp then δθ of each): the only columns
/// where a feature's nullspace-projected Jacobian H_o is not zero.
std::vector<int> CloneColumns(const std::vector<int>& clone_indices) {
  std::vector<int> cols;
  cols.reserve(I::kCloneSize * clone_indices.size());
  for (const int j : clone_indices) {
    for (int k = 0; k < I::kCloneSize; ++k) cols.push_back(I::Clone(j) + k);
  }
  return cols;
}

}  // namespace

ProjectedFeature ProjectFeature(const Estimator& est, const Camera& camera,
                                const std::vector<int>& clone_indices,
                                const std::vector<Vector2d>& xn, const Vector3d& p_NF,
                                double sigma_n, const GroundRow* ground) {
  const int M = static_cast<int>(clone_indices.size());
  const int n = est.ErrorSize();
  const int rows = 2 * M + (ground ? 1 : 0);
  // H_x over the feature's own columns only (its clones', then the ground height's): zero
  // elsewhere, and so is its projection.
  std::vector<int> columns = CloneColumns(clone_indices);
  if (ground) columns.push_back(ground->index);  // after the clones: still increasing
  const int c = static_cast<int>(columns.size());
  MatrixXd H_x = MatrixXd::Zero(rows, c);
  MatrixXd H_f(rows, 3);
  VectorXd r(rows);
  for (int i = 0; i < M; ++i) {
    const PoseClone& cl = est.clones()[clone_indices[i]];
    CameraPointJacobians J;
    const Vector3d p_C = CameraFramePoint(camera, cl.q_BN.toRotationMatrix(), cl.p_NB, p_NF, &J);
    // Normalised projection (x/z, y/z) and its Jacobian (math.md 4.2 with f = 1).
    const NormalisedProjection pi = ProjectNormalised(p_C);
    const Eigen::Matrix<double, 2, 3>& J_pi = pi.J;
    r.segment<2>(2 * i) = xn[i] - pi.xn;
    const int o = I::kCloneSize * i;
    H_x.block<2, 3>(2 * i, o + I::kCloneP) = J_pi * J.J_pCF_dp;  // math.md (4.4)
    H_x.block<2, 3>(2 * i, o + I::kCloneTheta) = J_pi * J.J_pCF_dtheta;
    H_f.block<2, 3>(2 * i, 0) = J_pi * J.J_pCF_pNF;
  }
  if (ground) {
    // 0 = u·p_f − h_g + n_g, whitened to the pixels' σ_n.
    const double s = sigma_n / ground->sigma_m;
    r(2 * M) = s * (ground->height_m - ground->up.dot(p_NF));
    H_f.row(2 * M) = s * ground->up.transpose();
    H_x(2 * M, c - 1) = -s;
  }
  // Left nullspace of H_f: apply Qᵀ of its QR (its three reflectors, O(rows·c)) and drop the
  // first 3 rows (math.md §6.4).
  const Eigen::HouseholderQR<MatrixXd> qr(H_f);
  ProjectedFeature out;
  out.H_x_c = H_x;
  H_x.applyOnTheLeft(qr.householderQ().adjoint());
  r.applyOnTheLeft(qr.householderQ().adjoint());
  out.dof = rows - 3;
  out.H_o = MatrixXd::Zero(out.dof, n);
  out.H_o(Eigen::all, columns) = H_x.bottomRows(out.dof);
  out.r_o = r.tail(out.dof);
  out.H_xf = MatrixXd::Zero(3, n);
  out.H_xf(Eigen::all, columns) = H_x.topRows<3>();
  out.r_f = r.head<3>();
  out.R_f = qr.matrixQR().topRows<3>().triangularView<Eigen::Upper>();
  out.columns = std::move(columns);
  out.qr_f = qr;
  return out;
}

MatrixXd ProjectedCovariance(const ProjectedFeature& pf, const MatrixXd& P) {
  const auto rows = pf.H_x_c.rows();
  const auto c = static_cast<Eigen::Index>(pf.columns.size());
  if (pf.dof != rows - 3 || pf.H_x_c.cols() != c) {
    // A ground row appended after the projection (AppendGroundRow): over the columns, densely.
    const MatrixXd H_c = pf.H_o(Eigen::all, pf.columns);
    MatrixXd out = MatrixXd::Zero(3 + pf.dof, 3 + pf.dof);
    out.bottomRightCorner(pf.dof, pf.dof) = H_c * P(pf.columns, pf.columns) * H_c.transpose();
    return out;
  }
  MatrixXd A(rows, rows);
  if (c == 3 * rows) {
    // Block diagonal: clone i's rows 2i, 2i + 1 over its columns 6i .. 6i + 5 (contiguous in P).
    constexpr int kB = I::kCloneSize;
    const auto M = rows / 2;
    for (Eigen::Index i = 0; i < M; ++i) {
      const auto h_i = pf.H_x_c.block<2, kB>(2 * i, kB * i);
      for (Eigen::Index j = 0; j <= i; ++j) {
        const Eigen::Matrix<double, 2, kB> T =
            h_i * P.block<kB, kB>(pf.columns[kB * i], pf.columns[kB * j]);
        const Eigen::Matrix2d A_ij = T * pf.H_x_c.block<2, kB>(2 * j, kB * j).transpose();
        A.block<2, 2>(2 * i, 2 * j) = A_ij;
        A.block<2, 2>(2 * j, 2 * i) = A_ij.transpose();
      }
    }
  } else {
    A = pf.H_x_c * P(pf.columns, pf.columns) * pf.H_x_c.transpose();  // with the ground row
  }
  A.applyOnTheLeft(pf.qr_f.householderQ().adjoint());
  A.applyOnTheRight(pf.qr_f.householderQ());
  return A;
}

GroundInnovation GroundRowInnovation(const ProjectedFeature& pf, const GroundRow& g,
                                     const Vector3d& p_NF, double sigma_n, const MatrixXd& P) {
  GroundInnovation out;
  // gᵀ = uᵀ R_f⁻¹: solve R_fᵀ y = u.
  const Vector3d y = pf.R_f.triangularView<Eigen::Upper>().transpose().solve(g.up);
  out.r = (g.height_m - g.up.dot(p_NF)) - y.dot(pf.r_f);
  const int c = static_cast<int>(pf.columns.size());
  out.H.resize(c + 1);
  for (int k = 0; k < c; ++k) out.H(k) = -y.dot(pf.H_xf.col(pf.columns[k]));
  out.H(c) = -1.0;
  out.noise_var_pixels = sigma_n * sigma_n * y.squaredNorm();
  // H P Hᵀ over the feature's columns and h_g's, read from P in place (no block copied).
  const auto column = [&](int k) { return k < c ? pf.columns[k] : g.index; };
  double hph = 0.0;
  for (int a = 0; a <= c; ++a) {
    double s = 0.0;
    for (int b = 0; b <= c; ++b) s += P(column(b), column(a)) * out.H(b);
    hph += out.H(a) * s;
  }
  out.predicted_var = hph + out.noise_var_pixels;
  return out;
}

void AppendGroundRow(ProjectedFeature& pf, const GroundInnovation& gi, const GroundRow& g,
                     double sigma_n) {
  const double k = sigma_n / std::sqrt(g.sigma_m * g.sigma_m + gi.noise_var_pixels);
  const int n = static_cast<int>(pf.H_o.cols());
  pf.H_o.conservativeResize(pf.dof + 1, n);
  pf.H_o.row(pf.dof).setZero();
  const int c = static_cast<int>(pf.columns.size());
  for (int i = 0; i < c; ++i) pf.H_o(pf.dof, pf.columns[i]) = k * gi.H(i);
  pf.H_o(pf.dof, g.index) = k * gi.H(c);
  pf.r_o.conservativeResize(pf.dof + 1);
  pf.r_o(pf.dof) = k * gi.r;
  ++pf.dof;
  pf.columns.push_back(g.index);
}

MsckfUpdater::MsckfUpdater(const VisualOptions& options, const Camera& camera,
                           double pixel_sigma_px)
    : options_(options), camera_(camera), sigma_n_(pixel_sigma_px / camera.fx()) {
  options_.Validate("estimator.visual");
  if (!(pixel_sigma_px > 0.0)) {
    throw InputError("pixel sigma must be > 0, got " + std::to_string(pixel_sigma_px));
  }
}

LandmarkObservation ObserveLandmark(const Estimator& est, const Camera& camera, int k,
                                    const Vector2d& xn, bool first_estimate) {
  CameraPointJacobians J;
  const StateLandmark& l = est.landmarks()[k];
  const Vector3d p_C = CameraFramePoint(camera, est.state().R_BN(), est.state().p_NB, l.p_N, &J);
  const NormalisedProjection pi = ProjectNormalised(p_C);
  LandmarkObservation obs;
  obs.k = k;
  obs.depth_m = p_C.z();
  obs.r = xn - pi.xn;
  if (first_estimate) {
    CameraPointJacobians J0;
    const Vector3d p_C0 =
        CameraFramePoint(camera, est.state().R_BN(), est.state().p_NB, l.p_N_first, &J0);
    const NormalisedProjection pi0 = ProjectNormalised(p_C0);
    obs.H_pose << pi0.J * J0.J_pCF_dp, pi0.J * J0.J_pCF_dtheta;
    obs.H_f = pi0.J * J0.J_pCF_pNF;
    return obs;
  }
  obs.H_pose << pi.J * J.J_pCF_dp, pi.J * J.J_pCF_dtheta;
  obs.H_f = pi.J * J.J_pCF_pNF;
  return obs;
}

bool MsckfUpdater::WellLocated(const Estimator& est, const ProjectedFeature& pf,
                               const Eigen::Matrix3d& C_f, const Vector3d& p_NF) const {
  // The landmark's covariance after Estimator::AugmentLandmark: R_f⁻¹(H_xf P H_xfᵀ + σ² I)R_f⁻ᵀ.
  const double depth = CameraFramePoint(camera_, est.state().R_BN(), est.state().p_NB, p_NF).z();
  if (!(depth > 0.0)) return false;
  Eigen::Matrix3d C = C_f;
  C.diagonal().array() += sigma_n_ * sigma_n_;
  const Eigen::Matrix3d R_inv =
      pf.R_f.triangularView<Eigen::Upper>().solve(Eigen::Matrix3d::Identity());
  const Eigen::Matrix3d P_ff = R_inv * C * R_inv.transpose();
  const double sigma_max =
      std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(P_ff).eigenvalues().maxCoeff());
  return sigma_max < options_.slam_max_relative_sigma * depth;
}

void MsckfUpdater::MarginalizeLostLandmarks(Estimator& est, const CameraFrame& frame) {
  std::unordered_set<std::uint64_t> seen;
  for (const FeatureObservation& f : frame.features) {
    if (f.xn.allFinite()) seen.insert(f.id);
  }
  const Eigen::Matrix3d R_BN = est.state().R_BN();
  for (int k = est.num_landmarks() - 1; k >= 0; --k) {
    const StateLandmark& l = est.landmarks()[k];
    const auto it = tracks_.find(l.id);
    const bool in_frame = seen.count(l.id) > 0;
    const bool in_front = CameraFramePoint(camera_, R_BN, est.state().p_NB, l.p_N).z() > 0.0;
    const bool missed = it != tracks_.end() && it->second.slam_misses >= options_.slam_max_misses;
    if (in_frame && in_front && !missed) continue;
    est.MarginalizeLandmark(k);
    ++stats_.slam_marginalized;
    if (it != tracks_.end()) {
      it->second.obs.clear();
      it->second.slam_misses = 0;
      if (!in_frame) tracks_.erase(it);
    }
  }
}

std::vector<LandmarkObservation> MsckfUpdater::SlamObservations(const Estimator& est,
                                                                const CameraFrame& frame,
                                                                const MatrixXd& P) {
  std::vector<LandmarkObservation> out;
  if (est.num_landmarks() == 0) return out;
  const double sigma2 = sigma_n_ * sigma_n_;
  const double gate = ChiSquareQuantile(options_.gate_probability, 2);
  for (const FeatureObservation& f : frame.features) {
    if (!f.xn.allFinite()) continue;
    const int k = est.FindLandmark(f.id);
    if (k < 0) continue;
    const LandmarkObservation obs =
        ObserveLandmark(est, camera_, k, f.xn, options_.slam_first_estimate_jacobians);
    // Gate: S = H P Hᵀ + σ² I over the pose and landmark blocks.
    const std::array<int, 3> at = {I::kP, I::kTheta, est.LandmarkIndex(k)};
    Eigen::Matrix<double, 9, 9> P_s;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) P_s.block<3, 3>(3 * a, 3 * b) = P.block<3, 3>(at[a], at[b]);
    }
    Eigen::Matrix<double, 2, 9> H_s;
    H_s << obs.H_pose, obs.H_f;
    Eigen::Matrix2d S = H_s * P_s * H_s.transpose();
    S.diagonal().array() += sigma2;
    const double nis = obs.r.dot(S.ldlt().solve(obs.r));
    Track& track = tracks_[f.id];
    if (!(obs.depth_m > 0.0) || !(nis < gate)) {
      ++stats_.slam_rejected_gate;
      ++track.slam_misses;
      continue;
    }
    track.slam_misses = 0;
    out.push_back(obs);
  }
  return out;
}

void MsckfUpdater::DropClone(Estimator& est, int j) {
  if (on_clone_leaving_) on_clone_leaving_(est, j);
  const TimeNs t = est.clones()[j].t_ns;
  for (auto& [id, track] : tracks_) {
    std::erase_if(track.obs, [t](const auto& o) { return o.first == t; });
  }
  est.MarginalizeClone(j);
}

double MsckfUpdater::MedianParallax(const Estimator& est, const CameraFrame& frame) const {
  if (est.num_clones() == 0) return 0.0;
  const TimeNs t_last = est.clones().back().t_ns;
  // Bearings at the last clone seen from the current camera: R_CcCl = R_CB R_BcN R_BlNᵀ R_CBᵀ.
  const Eigen::Matrix3d& R_CB = camera_.R_CB();
  const Eigen::Matrix3d R =
      R_CB * (est.state().R_BN() * last_clone_q_.toRotationMatrix().transpose()) * R_CB.transpose();
  std::vector<double> px;
  for (const FeatureObservation& f : frame.features) {
    const auto it = tracks_.find(f.id);
    if (it == tracks_.end() || it->second.obs.empty() || it->second.obs.back().first != t_last ||
        !f.xn.allFinite()) {
      continue;
    }
    const Eigen::Vector3d b = R * it->second.obs.back().second.homogeneous();
    if (b.z() <= 1e-6) continue;
    px.push_back((f.xn - b.hnormalized()).norm());
  }
  if (px.empty()) return 0.0;
  return UpperMedian(std::move(px));
}

std::vector<UpdateReport> MsckfUpdater::ProcessFrame(Estimator& est, const CameraFrame& frame) {
  const auto t_frame = std::chrono::steady_clock::now();
  ++stats_.frames;
  std::vector<UpdateReport> reports;
  for (const FeatureObservation& f : frame.features) {
    if (!f.xn.allFinite()) continue;
    Track& track = tracks_[f.id];
    if (track.first_seen_ns < 0) track.first_seen_ns = frame.t_ns;
    track.last_seen_ns = frame.t_ns;
  }
  const bool keyframe =
      est.num_clones() == 0 ||
      (est.state().p_NB - last_clone_p_).norm() >= options_.keyframe_distance_m ||
      (options_.keyframe_max_interval_s > 0.0 &&
       ToSeconds(frame.t_ns - last_clone_t_ns_) >= options_.keyframe_max_interval_s) ||
      (options_.keyframe_parallax > 0.0 &&
       MedianParallax(est, frame) >= options_.keyframe_parallax);
  if (!keyframe) {
    // Tracks that ended since the last keyframe are processed at the next keyframe; drop tracks
    // that ended without enough clones so the map does not grow.
    stats_.frame_ms.Add(MsSince(t_frame));
    return reports;
  }
  ++stats_.keyframes;
  MarginalizeLostLandmarks(est, frame);
  est.AugmentClone();
  last_clone_p_ = est.state().p_NB;
  last_clone_q_ = est.state().q_BN;
  last_clone_t_ns_ = frame.t_ns;
  const TimeNs t_clone = est.clones().back().t_ns;
  for (const FeatureObservation& f : frame.features) {
    // A landmark's observations go to the landmark update below, not into its track.
    if (f.xn.allFinite() && est.FindLandmark(f.id) < 0) {
      tracks_[f.id].obs.emplace_back(t_clone, f.xn);
    }
  }

  // Between updates (update_every_keyframes > 1) the tracks keep their observations and the
  // window its clones: nothing is used or dropped until the next update.
  if (++keyframes_since_update_ < options_.update_every_keyframes) {
    stats_.frame_ms.Add(MsSince(t_frame));
    return reports;
  }
  keyframes_since_update_ = 0;
  // Features to use now: tracks that ended, and tracks seen by a clone that is about to leave
  // (the oldest ones beyond max_clones).
  const int leaving = std::max(0, est.num_clones() - est.options().max_clones);
  const TimeNs t_last_leaving = leaving > 0 ? est.clones()[leaving - 1].t_ns : 0;
  std::vector<std::uint64_t> candidates;
  for (auto& [id, track] : tracks_) {
    // A state copied in from another filter (the integrity gate's restore from its monitor) can
    // hold a landmark this updater still tracks: the state owns the feature from then on.
    if (!track.obs.empty() && est.FindLandmark(id) >= 0) track.obs.clear();
    const bool ended = track.last_seen_ns < frame.t_ns;
    const bool loses_a_clone =
        leaving > 0 && !track.obs.empty() && track.obs.front().first <= t_last_leaving;
    if (ended || loses_a_clone) candidates.push_back(id);
  }
  std::sort(candidates.begin(), candidates.end());

  const auto t_tri = std::chrono::steady_clock::now();
  const MatrixXd P = est.Covariance();
  // The ground under the camera (visual.ground): its height state, when there is one.
  const GroundOptions& go = options_.ground;
  const Vector3d up = -est.options().g_N.normalized();
  const Vector3d camera_now = CameraCentre(camera_, est.state().R_BN(), est.state().p_NB);
  const int ig = go.enabled ? est.AuxIndex(AuxKind::kGroundHeight) : -1;
  std::vector<double> ground_heights;  // of the features below the camera, to start h_g from
  std::vector<ProjectedFeature> accepted;
  std::vector<Vector3d> triangulated;  // p_NF of each accepted feature
  struct Promotion {
    std::uint64_t id;
    std::size_t accepted;  // index in `accepted`
    TimeNs first_seen_ns;
  };
  std::vector<Promotion> promote;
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
      views.push_back(
          {CameraCentre(camera_, R_BN, c.p_NB), CameraAttitude(camera_, R_BN), z, sigma_n_});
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
    // Gate (math.md §6.4): r_oᵀ (H_o P H_oᵀ + σ² I)⁻¹ r_o < χ²_{2M−3}(p), S from the structure
    // of H_x and the projection (ProjectedCovariance).
    const MatrixXd C = ProjectedCovariance(pf, P);
    MatrixXd S = C.bottomRightCorner(pf.dof, pf.dof);
    S.diagonal().array() += sigma2;
    pf.nis = pf.r_o.dot(S.ldlt().solve(pf.r_o));
    if (!(pf.nis < ChiSquareQuantile(options_.gate_probability, pf.dof))) {
      ++stats_.features_rejected_gate;
      continue;
    }
    // Still tracked while the window cuts it: a candidate to stay in the state, if it is well
    // located (a chance-consistent wrong track triangulates far or vaguely, and once in the
    // state it would be updated again at every keyframe).
    if (!ended && est.num_landmarks() < options_.max_slam_features) {
      if (WellLocated(est, pf, C.topLeftCorner<3, 3>(), tri.p_N)) {
        promote.push_back({id, accepted.size(), track.first_seen_ns});
      } else {
        ++stats_.slam_rejected_init;
      }
    }
    const bool promoted = !promote.empty() && promote.back().accepted == accepted.size();
    if (go.enabled && up.dot(camera_now - tri.p_N) >= go.min_depth_below_m) {
      if (ig < 0) {
        ground_heights.push_back(up.dot(tri.p_N));
      } else if (!promoted) {  // a new landmark's dropped rows initialise it (no ground row)
        // The ground row's innovation, with the pose's uncertainty in it (the scale the ground
        // is there to correct): gated on its own, so that a feature off the ground (a roof, a
        // tree) keeps its pixel rows. The roughness of the ground is learnt from the same
        // innovations (the share the filter does not predict).
        GroundRow g{ig, (*est.Aux(AuxKind::kGroundHeight))(0), 0.0, up};
        const GroundInnovation gi = GroundRowInnovation(pf, g, tri.p_N, sigma_n_, P);
        const double rough = std::max(0.0, ground_roughness_var_);
        const double var_g = go.sigma_m * go.sigma_m + rough;
        const double var = gi.predicted_var + var_g;
        const double d2 = gi.r * gi.r;
        if (go.adaptive_roughness) {
          // E[d²] = predicted + σ_g² + relief: the running mean of what is left (negative on
          // flat ground, where n_g is less than sigma_m), the squared innovation capped at 9 σ².
          // Floored at −sigma_m² (perfectly flat ground), so that the uncertain start of h_g,
          // whose variance is in the prediction, does not make the relief look negative for long.
          const double excess =
              std::max(-go.sigma_m * go.sigma_m,
                       std::min(d2, 9.0 * var) - gi.predicted_var - go.sigma_m * go.sigma_m);
          ground_roughness_var_ += go.roughness_gain * (excess - ground_roughness_var_);
        }
        if (rough > go.max_roughness_m * go.max_roughness_m) {
          ++stats_.ground_rows_rough;  // not flat: one ground height does not describe it
        } else if (d2 < ChiSquareQuantile(options_.gate_probability, 1) * var) {
          g.sigma_m = std::sqrt(var_g);
          AppendGroundRow(pf, gi, g, sigma_n_);
          ++stats_.ground_rows;
        } else {
          ++stats_.ground_rows_rejected;
        }
      }
    }
    rows += pf.dof;
    accepted.push_back(std::move(pf));
    triangulated.push_back(tri.p_N);
  }
  // The youngest tracks first: a track the window cuts for the first time entered the image one
  // window ago and has the most of its life ahead; one cut before is about to leave.
  std::stable_sort(promote.begin(), promote.end(), [](const Promotion& a, const Promotion& b) {
    return a.first_seen_ns > b.first_seen_ns;
  });
  const int room = std::max(0, options_.max_slam_features - est.num_landmarks());
  if (static_cast<int>(promote.size()) > room) promote.resize(room);
  const std::vector<LandmarkObservation> slam = SlamObservations(est, frame, P);
  rows += 2 * static_cast<int>(slam.size());
  stats_.triangulation_ms_total += MsSince(t_tri);

  if (rows > 0) {
    const auto t_upd = std::chrono::steady_clock::now();
    // New landmarks first, from the rows the nullspace projection drops (no information about
    // the state); the stacked update then corrects them through their cross-covariance.
    // Each new landmark goes in front of the auxiliary states (estimator.h): a column of the
    // projection's layout at or after aux_start moves by 3 per landmark added since.
    const int aux_start = I::Size(est.num_clones(), est.num_landmarks());
    int added = 0;
    auto moved = [&](int col) { return col >= aux_start ? col + 3 * added : col; };
    for (const Promotion& pr : promote) {
      const ProjectedFeature& pf = accepted[pr.accepted];
      MatrixXd H_xf = MatrixXd::Zero(3, est.ErrorSize());
      for (const int col : pf.columns) H_xf.col(moved(col)) = pf.H_xf.col(col);
      est.AugmentLandmark(pr.id, triangulated[pr.accepted], H_xf, pf.R_f, pf.r_f,
                          sigma2 * Eigen::Matrix3d::Identity());
      ++stats_.slam_initialized;
      ++added;
    }
    // Two independent blocks, each formed over the columns where it is not zero (c of the n):
    // the features' rows over their clones' columns (and the ground height's), QR-compressed,
    // and the landmarks' two rows each over the current pose and the landmark. Estimator::Update
    // fuses them as one stacked measurement, block after block, which is the stacked update
    // exactly at the blocks' cost: the stack's compression would have filled the landmark rows
    // into every clone column (m = c of the whole stack instead of c_features + 2 landmarks).
    std::vector<UpdateBlock> blocks;
    if (!accepted.empty()) {
      std::vector<int> cols;
      for (const ProjectedFeature& pf : accepted) {
        for (const int col : pf.columns) cols.push_back(moved(col));
      }
      std::sort(cols.begin(), cols.end());
      cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
      const int c = static_cast<int>(cols.size());
      const int feature_rows = rows - 2 * static_cast<int>(slam.size());
      MatrixXd H = MatrixXd::Zero(feature_rows, c);
      VectorXd r(feature_rows);
      int row = 0;
      for (const ProjectedFeature& pf : accepted) {
        for (const int col : pf.columns) {
          const auto at = std::lower_bound(cols.begin(), cols.end(), moved(col)) - cols.begin();
          H.col(at).segment(row, pf.dof) = pf.H_o.col(col);
        }
        r.segment(row, pf.dof) = pf.r_o;
        row += pf.dof;
      }
      // QR compression when there are more rows than columns (math.md §6.4); R stays σ² I. Qᵀ
      // is applied to r as its Householder reflectors (O(rows·c)), never formed (rows² entries).
      if (feature_rows > c) {
        const Eigen::HouseholderQR<MatrixXd> qr(H);
        H = qr.matrixQR().topRows(c).triangularView<Eigen::Upper>();
        r = (qr.householderQ().adjoint() * r).head(c).eval();
      }
      const auto m = r.size();
      blocks.push_back(
          {std::move(H), std::move(cols), std::move(r), sigma2 * MatrixXd::Identity(m, m)});
    }
    if (!slam.empty()) {
      // Columns: δp and δθ of the current pose, then each landmark's in state order (landmarks
      // follow the core states and the clones).
      std::vector<std::pair<int, std::size_t>> order;  // (landmark column, observation)
      for (std::size_t k = 0; k < slam.size(); ++k) {
        order.emplace_back(est.LandmarkIndex(slam[k].k), k);
      }
      std::sort(order.begin(), order.end());
      static_assert(I::kP + 3 == I::kTheta, "the pose's δp and δθ are adjacent");
      std::vector<int> cols;
      for (int k = 0; k < 6; ++k) cols.push_back(I::kP + k);
      const int landmark_rows = 2 * static_cast<int>(slam.size());
      MatrixXd H = MatrixXd::Zero(landmark_rows, 6 + I::kLandmarkSize * slam.size());
      VectorXd r(landmark_rows);
      int row = 0;
      for (const auto& [l, k] : order) {
        const LandmarkObservation& o = slam[k];
        const int at = static_cast<int>(cols.size());
        for (int d = 0; d < I::kLandmarkSize; ++d) cols.push_back(l + d);
        H.block<2, 6>(row, 0) = o.H_pose;
        H.block<2, 3>(row, at) = o.H_f;
        r.segment<2>(row) = o.r;
        row += 2;
      }
      blocks.push_back({std::move(H), std::move(cols), std::move(r),
                        sigma2 * MatrixXd::Identity(landmark_rows, landmark_rows)});
    }
    reports.push_back(
        est.Update(blocks, std::numeric_limits<double>::infinity(), MeasurementKind::kCamera));
    stats_.features_used += static_cast<int>(accepted.size());
    stats_.slam_updates += static_cast<int>(slam.size());
    ++stats_.updates;
    stats_.update_ms_total += MsSince(t_upd);
  }
  if (ig < 0 && !ground_heights.empty()) {
    // The first features below the camera: the ground height state starts at their median.
    std::nth_element(ground_heights.begin(),
                     ground_heights.begin() + static_cast<long>(ground_heights.size() / 2),
                     ground_heights.end());
    const double h0 = ground_heights[ground_heights.size() / 2];
    est.AddIndependentAux(AuxKind::kGroundHeight, VectorXd::Constant(1, h0),
                          MatrixXd::Constant(1, 1, go.sigma0_m * go.sigma0_m),
                          go.walk_m_per_sqrt_s);
  }
  while (est.num_clones() > est.options().max_clones) DropClone(est, 0);
  stats_.frame_ms.Add(MsSince(t_frame));
  return reports;
}

}  // namespace vigil
