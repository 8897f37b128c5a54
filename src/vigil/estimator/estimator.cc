#include "vigil/estimator/estimator.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/core/units.h"

namespace vigil {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
using I = ErrorIndex;

namespace {

Matrix15d InitialCovariance(const InitialSigmas& s) {
  Vector15d sigma;
  sigma << Vector3d::Constant(s.p_m), Vector3d::Constant(s.theta_deg * kDegToRad),
      Vector3d::Constant(s.v_mps), Vector3d::Constant(s.beta_a_mps2),
      Vector3d::Constant(s.beta_w_rps);
  return sigma.array().square().matrix().asDiagonal();
}

// Bounds on a believable GPS position covariance: tighter than 1 mm or looser than 10 km σ is a
// broken receiver message, not a measurement.
constexpr double kMinGpsVariance = 1e-6;  // m²
constexpr double kMaxGpsVariance = 1e8;   // m²

std::string CheckCovariance(const Matrix3d& R) {
  if (!R.allFinite()) return "non-finite covariance";
  if ((R - R.transpose()).norm() > 1e-9 * (1.0 + R.norm())) return "covariance not symmetric";
  const Eigen::SelfAdjointEigenSolver<Matrix3d> eig(R);
  const Vector3d& ev = eig.eigenvalues();
  if (ev.minCoeff() < kMinGpsVariance) return "covariance not positive definite or below 1 mm²";
  if (ev.maxCoeff() > kMaxGpsVariance) return "covariance absurdly large";
  return "";
}

}  // namespace

Estimator::Estimator(const EstimatorOptions& options, const ImuNoise& imu_noise,
                     const NominalState& x0)
    : options_(options), imu_noise_(imu_noise), x_(x0), P_II_(InitialCovariance(options.initial)) {
  options_.Validate("estimator");
  imu_noise_.Validate("estimator.imu_noise");
  P_IC_.resize(I::kCoreSize, 0);
  P_CC_.resize(0, 0);
}

Estimator::Estimator(const EstimatorOptions& options, const ImuNoise& imu_noise,
                     const NominalState& x0, const Matrix15d& P0)
    : Estimator(options, imu_noise, x0) {
  if (!P0.allFinite() || (P0 - P0.transpose()).norm() > 1e-9 * (1.0 + P0.norm())) {
    throw InputError("Estimator: initial covariance not finite or not symmetric");
  }
  P_II_ = P0;
}

void Estimator::Step(const ImuStepInput& u) {
  // math.md §3.3: noise at the pre-step state, transition over the step (see propagation.h).
  const NominalState x_next = PropagateNominal(x_, u, options_.g_N);
  const VelocityErrorFrame frame = options_.velocity_error_frame();
  const ErrorTransition phi = ComputeErrorTransition(x_, x_next, u, options_.g_N, frame);
  const Matrix15d Q_d = DiscreteProcessNoise(x_, imu_noise_, u.dt_s, frame);
  x_ = x_next;
  PropagateCoreCovariance(phi, Q_d, P_II_);
  // Auxiliary states (state.h AuxBlock): random walks, Φ = 1, Q = walk²·Δt; Gauss–Markov
  // processes, Φ = e^{−Δt/τ} on the estimate, its rows and columns, Q = walk²·τ/2·(1 − Φ²).
  // Scaling P_IC's columns commutes with the pending core transition applied from the left.
  int a = ErrorIndex::Size(num_clones(), num_landmarks()) - I::kCoreSize;
  for (AuxBlock& b : aux_) {
    const int k = static_cast<int>(b.value.size());
    if (b.tau_s > 0.0) {
      const double f = std::exp(-u.dt_s / b.tau_s);
      b.value *= f;
      P_CC_.middleRows(a, k) *= f;
      P_CC_.middleCols(a, k) *= f;
      P_IC_.middleCols(a, k) *= f;
      const double q = b.walk * b.walk * 0.5 * b.tau_s * (1.0 - f * f);
      for (int i = 0; i < k; ++i) P_CC_(a + i, a + i) += q;
    } else {
      const double q = b.walk * b.walk * u.dt_s;
      for (int i = 0; i < k; ++i) P_CC_(a + i, a + i) += q;
    }
    a += k;
  }
  if (P_IC_.cols() > 0) {
    phi_acc_ = Compose(phi, phi_acc_);
    phi_pending_ = true;
  }
}

void Estimator::Propagate(const ImuSample& imu) {
  if (last_imu_ && imu.t_ns > x_.t_ns) {
    const Vector3d w_m = 0.5 * (last_imu_->w_B + imu.w_B);
    const Vector3d a_m = 0.5 * (last_imu_->a_B + imu.a_B);
    ImuStepInput u{w_m - x_.beta_w, a_m - x_.beta_a, ToSeconds(imu.t_ns - x_.t_ns)};
    Step(u);
    x_.t_ns = imu.t_ns;  // exact, whatever rounding the step's seconds had
  }
  last_imu_ = imu;
}

void Estimator::PropagateTo(TimeNs t_ns) {
  if (!last_imu_ || t_ns <= x_.t_ns) return;
  ImuStepInput u{last_imu_->w_B - x_.beta_w, last_imu_->a_B - x_.beta_a, ToSeconds(t_ns - x_.t_ns)};
  Step(u);
  x_.t_ns = t_ns;
}

void Estimator::SetAuxProcess(AuxKind kind, double walk, double tau_s) {
  VIGIL_CHECK(tau_s >= 0.0 && walk >= 0.0, "SetAuxProcess: negative walk or correlation time");
  for (AuxBlock& b : aux_) {
    if (b.kind == kind) b.walk = walk, b.tau_s = tau_s;
  }
}

void Estimator::SetMaxClones(int max_clones) {
  EstimatorOptions o = options_;
  o.max_clones = max_clones;
  o.Validate("estimator");
  options_ = o;
}

void Estimator::FlushCrossTerms() {
  if (!phi_pending_) return;
  ApplyTransitionLeft(phi_acc_, P_IC_);
  phi_acc_ = ErrorTransition::Identity();
  phi_pending_ = false;
}

MatrixXd Estimator::Covariance() {
  FlushCrossTerms();
  const int n = ErrorSize();
  MatrixXd P(n, n);
  P.topLeftCorner<I::kCoreSize, I::kCoreSize>() = P_II_;
  if (n > I::kCoreSize) {
    const int c = n - I::kCoreSize;
    P.topRightCorner(I::kCoreSize, c) = P_IC_;
    P.bottomLeftCorner(c, I::kCoreSize) = P_IC_.transpose();
    P.bottomRightCorner(c, c) = P_CC_;
  }
  return P;
}

void Estimator::SetCovariance(const MatrixXd& P) {
  const int c = static_cast<int>(P.rows()) - I::kCoreSize;
  P_II_ = P.topLeftCorner<I::kCoreSize, I::kCoreSize>();
  P_IC_ = P.topRightCorner(I::kCoreSize, c);
  P_CC_ = P.bottomRightCorner(c, c);
}

void Estimator::InflatePositionVelocity(double factor) {
  if (!std::isfinite(factor) || factor < 1.0) {
    throw InputError("InflatePositionVelocity: factor must be finite and >= 1, got " +
                     std::to_string(factor));
  }
  if (factor == 1.0) return;
  // Added, not scaled: a common translation of the current pose and every clone, with
  // covariance (factor - 1) P_pp, and a velocity error with covariance (factor - 1) P_vv. The
  // correlations with attitude and biases are left as they are, so that a large position
  // correction afterwards does not leak into them.
  MatrixXd P = Covariance();
  const Eigen::Matrix3d Q_p = (factor - 1.0) * P_II_.block<3, 3>(I::kP, I::kP);
  const Eigen::Matrix3d Q_v = (factor - 1.0) * P_II_.block<3, 3>(I::kV, I::kV);
  std::vector<int> rows = {I::kP};
  for (int j = 0; j < num_clones(); ++j) rows.push_back(I::Clone(j) + I::kCloneP);
  for (int k = 0; k < num_landmarks(); ++k) rows.push_back(LandmarkIndex(k));
  for (const int a : rows) {
    for (const int b : rows) P.block<3, 3>(a, b) += Q_p;
  }
  P.block<3, 3>(I::kV, I::kV) += Q_v;
  SetCovariance(0.5 * (P + P.transpose()));
}

void Estimator::AugmentClone() {
  // math.md §6.4: P ← [P, P J_cᵀ; J_c P, J_c P J_cᵀ] with J_c selecting (δp, δθ).
  FlushCrossTerms();
  const int c = static_cast<int>(P_IC_.cols());
  // Rows of J_c P: the δp and δθ rows of the core, over core and clone columns.
  Eigen::Matrix<double, I::kCloneSize, Eigen::Dynamic> JP(I::kCloneSize, I::kCoreSize + c);
  JP.leftCols<I::kCoreSize>() << P_II_.middleRows<3>(I::kP), P_II_.middleRows<3>(I::kTheta);
  if (c > 0) JP.rightCols(c) << P_IC_.middleRows(I::kP, 3), P_IC_.middleRows(I::kTheta, 3);
  const Eigen::Matrix<double, 6, 6> JPJ =
      (Eigen::Matrix<double, 6, 6>() << JP.block<3, 3>(0, I::kP), JP.block<3, 3>(0, I::kTheta),
       JP.block<3, 3>(3, I::kP), JP.block<3, 3>(3, I::kTheta))
          .finished();

  MatrixXd P_IC(I::kCoreSize, c + I::kCloneSize);
  P_IC.leftCols(c) = P_IC_;
  P_IC.rightCols<I::kCloneSize>() = JP.leftCols<I::kCoreSize>().transpose();
  MatrixXd P_CC(c + I::kCloneSize, c + I::kCloneSize);
  P_CC.topLeftCorner(c, c) = P_CC_;
  P_CC.topRightCorner(c, I::kCloneSize) = JP.rightCols(c).transpose();
  P_CC.bottomLeftCorner(I::kCloneSize, c) = JP.rightCols(c);
  P_CC.bottomRightCorner<I::kCloneSize, I::kCloneSize>() = 0.5 * (JPJ + JPJ.transpose());
  P_IC_ = std::move(P_IC);
  P_CC_ = std::move(P_CC);
  if (c > I::kCloneSize * num_clones()) {
    // Appended after the landmarks and auxiliary states: move the new block in front of them.
    const int n_c = I::kCloneSize * num_clones();
    std::vector<int> keep;
    keep.reserve(static_cast<std::size_t>(c) + I::kCloneSize);
    for (int i = 0; i < n_c; ++i) keep.push_back(i);
    for (int i = 0; i < I::kCloneSize; ++i) keep.push_back(c + i);
    for (int i = n_c; i < c; ++i) keep.push_back(i);
    SelectAugmented(keep);
  }
  clones_.push_back(PoseClone{x_.t_ns, x_.p_NB, x_.q_BN});
}

void Estimator::SelectAugmented(const std::vector<int>& keep) {
  P_IC_ = P_IC_(Eigen::all, keep).eval();
  P_CC_ = P_CC_(keep, keep).eval();
}

void Estimator::AugmentLandmark(std::uint64_t id, const Vector3d& p_N, const MatrixXd& H_x,
                                const Matrix3d& H_f, const Vector3d& r, const Matrix3d& R) {
  const int n = ErrorSize();
  if (H_x.rows() != 3 || H_x.cols() != n) {
    throw InputError("AugmentLandmark: H_x must be 3 x " + std::to_string(n) + ", got " +
                     std::to_string(H_x.rows()) + " x " + std::to_string(H_x.cols()));
  }
  if (FindLandmark(id) >= 0) {
    throw InputError("AugmentLandmark: landmark " + std::to_string(id) +
                     " is already in the state");
  }
  const Eigen::FullPivLU<Matrix3d> lu(H_f);
  if (!p_N.allFinite() || !H_x.allFinite() || !H_f.allFinite() || !r.allFinite() ||
      !R.allFinite() || !lu.isInvertible()) {
    throw InputError("AugmentLandmark: landmark " + std::to_string(id) +
                     ": non-finite input or singular H_f");
  }
  // On the stored blocks (the whole P is neither assembled nor permuted): H_x P from the
  // columns where H_x is not zero (a feature's clones), and the new rows and columns inserted in
  // front of the auxiliary states.
  FlushCrossTerms();
  std::vector<int> nz;
  for (int k = 0; k < n; ++k) {
    if (!H_x.col(k).isZero(0.0)) nz.push_back(k);
  }
  const Matrix3d H_f_inv = lu.inverse();
  const MatrixXd H_nz = H_x(Eigen::all, nz);
  const MatrixXd HP = H_nz * CovarianceColumns(nz).transpose();  // 3 × n
  const MatrixXd P_fx = -H_f_inv * HP;                           // 3 × n
  Matrix3d P_ff = H_f_inv * (HP(Eigen::all, nz) * H_nz.transpose() + R) * H_f_inv.transpose();
  P_ff = 0.5 * (P_ff + P_ff.transpose()).eval();
  const int c = static_cast<int>(P_IC_.cols());
  const int at = c - aux_size_;  // the new landmark's offset in the C part
  const int after = c - at;
  constexpr int kL = I::kLandmarkSize;
  const auto P_fC = P_fx.rightCols(c);
  MatrixXd P_IC(I::kCoreSize, c + kL);
  P_IC << P_IC_.leftCols(at), P_fx.leftCols<I::kCoreSize>().transpose(), P_IC_.rightCols(after);
  MatrixXd P_CC(c + kL, c + kL);
  P_CC.topLeftCorner(at, at) = P_CC_.topLeftCorner(at, at);
  P_CC.topRightCorner(at, after) = P_CC_.topRightCorner(at, after);
  P_CC.bottomLeftCorner(after, at) = P_CC_.bottomLeftCorner(after, at);
  P_CC.bottomRightCorner(after, after) = P_CC_.bottomRightCorner(after, after);
  P_CC.block(at, 0, kL, at) = P_fC.leftCols(at);
  P_CC.block(at, at + kL, kL, after) = P_fC.rightCols(after);
  P_CC.block(0, at, at, kL) = P_fC.leftCols(at).transpose();
  P_CC.block(at + kL, at, after, kL) = P_fC.rightCols(after).transpose();
  P_CC.block<kL, kL>(at, at) = P_ff;
  P_IC_ = std::move(P_IC);
  P_CC_ = std::move(P_CC);
  const Vector3d p_new = p_N + H_f_inv * r;
  landmarks_.push_back(StateLandmark{id, p_new, p_new});
}

void Estimator::AddAux(AuxKind kind, const VectorXd& value, const MatrixXd& P_ax,
                       const MatrixXd& P_aa, double walk, double tau_s) {
  VIGIL_CHECK(AuxIndex(kind) < 0, "AddAux: auxiliary state already present");
  VIGIL_CHECK(tau_s >= 0.0 && walk >= 0.0, "AddAux: negative walk or correlation time");
  const int n = ErrorSize();
  const int k = AuxSize(kind);
  VIGIL_CHECK(value.size() == k && P_ax.rows() == k && P_ax.cols() == n && P_aa.rows() == k &&
                  P_aa.cols() == k,
              "AddAux: wrong sizes");
  const MatrixXd P = Covariance();
  MatrixXd P_new(n + k, n + k);
  P_new.topLeftCorner(n, n) = P;
  P_new.topRightCorner(n, k) = P_ax.transpose();
  P_new.bottomLeftCorner(k, n) = P_ax;
  P_new.bottomRightCorner(k, k) = 0.5 * (P_aa + P_aa.transpose());
  SetCovariance(P_new);
  aux_.push_back(AuxBlock{kind, value, walk, tau_s});
  aux_size_ += k;
}

void Estimator::AddIndependentAux(AuxKind kind, const VectorXd& value, const MatrixXd& P_aa,
                                  double walk, double tau_s) {
  if (AuxIndex(kind) >= 0 || value.size() != AuxSize(kind) || !value.allFinite() ||
      !P_aa.allFinite()) {
    throw InputError("AddIndependentAux: state present, wrong size or non-finite");
  }
  AddAux(kind, value, MatrixXd::Zero(AuxSize(kind), ErrorSize()), P_aa, walk, tau_s);
}

void Estimator::RemoveAux(AuxKind kind) {
  const int index = AuxIndex(kind);
  if (index < 0) return;
  const int k = AuxSize(kind);
  const int c = ErrorSize() - I::kCoreSize;
  const int from = index - I::kCoreSize;
  std::vector<int> keep;
  keep.reserve(static_cast<std::size_t>(c - k));
  for (int i = 0; i < c; ++i) {
    if (i < from || i >= from + k) keep.push_back(i);
  }
  SelectAugmented(keep);
  aux_.erase(
      std::find_if(aux_.begin(), aux_.end(), [kind](const AuxBlock& b) { return b.kind == kind; }));
  aux_size_ -= k;
}

int Estimator::AuxIndex(AuxKind kind) const {
  int a = ErrorIndex::Size(num_clones(), num_landmarks());
  for (const AuxBlock& b : aux_) {
    if (b.kind == kind) return a;
    a += static_cast<int>(b.value.size());
  }
  return -1;
}

const VectorXd* Estimator::Aux(AuxKind kind) const {
  for (const AuxBlock& b : aux_) {
    if (b.kind == kind) return &b.value;
  }
  return nullptr;
}

MatrixXd Estimator::AuxCovariance(AuxKind kind) {
  const int a = AuxIndex(kind);
  if (a < 0) return {};
  FlushCrossTerms();
  const int k = AuxSize(kind);
  return P_CC_.block(a - I::kCoreSize, a - I::kCoreSize, k, k);
}

void Estimator::MarginalizeLandmark(int k) {
  VIGIL_CHECK(k >= 0 && k < num_landmarks(), "MarginalizeLandmark: no such landmark");
  FlushCrossTerms();
  const int first = LandmarkIndex(k) - I::kCoreSize;
  std::vector<int> keep;
  for (int i = 0; i < static_cast<int>(P_IC_.cols()); ++i) {
    if (i < first || i >= first + I::kLandmarkSize) keep.push_back(i);
  }
  SelectAugmented(keep);
  landmarks_.erase(landmarks_.begin() + k);
}

int Estimator::FindLandmark(std::uint64_t id) const {
  for (int k = 0; k < num_landmarks(); ++k) {
    if (landmarks_[k].id == id) return k;
  }
  return -1;
}

void Estimator::MarginalizeClone(int j) {
  VIGIL_CHECK(j >= 0 && j < num_clones(), "MarginalizeClone: no such clone");
  FlushCrossTerms();
  const int first = I::kCloneSize * j;
  std::vector<int> keep;
  for (int i = 0; i < static_cast<int>(P_IC_.cols()); ++i) {
    if (i < first || i >= first + I::kCloneSize) keep.push_back(i);
  }
  SelectAugmented(keep);
  clones_.erase(clones_.begin() + j);
}

Eigen::Matrix<double, 12, 12> Estimator::ClonePairCovariance(int j, int k) const {
  VIGIL_CHECK(j >= 0 && j < num_clones() && k >= 0 && k < num_clones(),
              "ClonePairCovariance: no such clone");
  constexpr int n = I::kCloneSize;
  const int a = n * j, b = n * k;
  Eigen::Matrix<double, 12, 12> P;
  P.block<n, n>(0, 0) = P_CC_.block<n, n>(a, a);
  P.block<n, n>(0, n) = P_CC_.block<n, n>(a, b);
  P.block<n, n>(n, 0) = P_CC_.block<n, n>(b, a);
  P.block<n, n>(n, n) = P_CC_.block<n, n>(b, b);
  return P;
}

void Estimator::MoveCloneToBack(int j) {
  VIGIL_CHECK(j >= 0 && j < num_clones(), "MoveCloneToBack: no such clone");
  if (j + 1 == num_clones()) return;
  FlushCrossTerms();
  // Permutation of the clone blocks: j goes last of the clones, the others and the landmarks
  // keep their order.
  const int n = num_clones();
  constexpr int kB = I::kCloneSize;
  std::vector<int> keep;
  for (int i = 0; i < n; ++i) {
    if (i == j) continue;
    for (int e = 0; e < kB; ++e) keep.push_back(kB * i + e);
  }
  for (int e = 0; e < kB; ++e) keep.push_back(kB * j + e);
  for (int i = kB * n; i < static_cast<int>(P_IC_.cols()); ++i) keep.push_back(i);
  SelectAugmented(keep);
  const PoseClone moved = clones_[j];
  clones_.erase(clones_.begin() + j);
  clones_.push_back(moved);
}

void Estimator::Inject(const VectorXd& dx) {
  // math.md §3.5 injection, then the reset P ← G_r P G_rᵀ with G_r = I + ½[δθ]_× on every
  // attitude block (core and clones); left perturbation, so the sign is +.
  x_.p_NB += dx.segment<3>(I::kP);
  const Vector3d v_N = x_.v_N();
  x_.q_BN = (ExpQ(dx.segment<3>(I::kTheta)) * x_.q_BN).normalized();
  if (options_.velocity_error_frame() == VelocityErrorFrame::kWorld) {
    x_.v_B = x_.R_BN() * (v_N + dx.segment<3>(I::kV));
  } else {
    x_.v_B += dx.segment<3>(I::kV);
  }
  x_.beta_a += dx.segment<3>(I::kBetaA);
  x_.beta_w += dx.segment<3>(I::kBetaW);
  for (int j = 0; j < num_clones(); ++j) {
    const int o = I::Clone(j);
    clones_[j].p_NB += dx.segment<3>(o + I::kCloneP);
    clones_[j].q_BN = (ExpQ(dx.segment<3>(o + I::kCloneTheta)) * clones_[j].q_BN).normalized();
  }
  for (int k = 0; k < num_landmarks(); ++k) landmarks_[k].p_N += dx.segment<3>(LandmarkIndex(k));
  int a = ErrorIndex::Size(num_clones(), num_landmarks());
  for (AuxBlock& b : aux_) {
    b.value += dx.segment(a, b.value.size());
    a += static_cast<int>(b.value.size());
  }
}

UpdateReport Estimator::Update(const MatrixXd& H, const VectorXd& r, const MatrixXd& R, double gate,
                               MeasurementKind kind) {
  MatrixXd P = Covariance();
  UpdateSolution sol = EkfUpdate(P, H, r, R, gate, x_.t_ns, kind, options_.covariance_form);
  if (sol.report.accepted) {
    SetCovariance(P);
    InjectAndReset(sol.dx);
  }
  return sol.report;
}

UpdateReport Estimator::Update(const MatrixXd& H_c, const std::vector<int>& cols, const VectorXd& r,
                               const MatrixXd& R, double gate, MeasurementKind kind) {
  // On the stored blocks: the whole P is neither assembled nor split again (a scalar air-data
  // update then costs one pass over it instead of five).
  const int n = ErrorSize();
  for (const int c : cols)
    VIGIL_CHECK(c >= 0 && c < n, "Estimator::Update: column outside the state");
  FlushCrossTerms();
  UpdateFactors f = EkfUpdateFactors(CovarianceColumns(cols), H_c, cols, r, R, gate, x_.t_ns, kind,
                                     options_.covariance_form);
  if (f.solution.report.accepted) ApplyInPlace(f.decrement, f.solution.dx);
#if !defined(NDEBUG) || defined(VIGIL_CHECK_COVARIANCE)
  VIGIL_CHECK(IsCovariance(Covariance()), "Estimator::Update: covariance not PSD");
#endif
  return f.solution.report;
}

MatrixXd Estimator::CovarianceColumns(const std::vector<int>& cols) const {
  VIGIL_CHECK(!phi_pending_, "CovarianceColumns: cross terms not flushed");
  const int c = static_cast<int>(P_IC_.cols());
  MatrixXd P_c(I::kCoreSize + c, cols.size());
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const int j = cols[k];
    if (j < I::kCoreSize) {
      P_c.col(k).head<I::kCoreSize>() = P_II_.col(j);
      P_c.col(k).tail(c) = P_IC_.row(j).transpose();
    } else {
      P_c.col(k).head<I::kCoreSize>() = P_IC_.col(j - I::kCoreSize);
      P_c.col(k).tail(c) = P_CC_.col(j - I::kCoreSize);
    }
  }
  return P_c;
}

void Estimator::ApplyInPlace(const CovarianceDecrement& d, const VectorXd& dx) {
  // P ← P − L Rᵀ, the update's decrement, on each stored block (the cross block P_IC from the
  // decrement's rows I and columns C), in full: the symmetrisation after the reset below takes
  // the place of the dense update's lower triangle and mirror.
  const MatrixXd& right = d.right.size() == 0 ? d.left : d.right;
  const int c = static_cast<int>(P_IC_.cols());
  P_II_.noalias() -= d.left.topRows<I::kCoreSize>() * right.topRows<I::kCoreSize>().transpose();
  if (c > 0) {
    P_IC_.noalias() -= d.left.topRows<I::kCoreSize>() * right.bottomRows(c).transpose();
    P_CC_.noalias() -= d.left.bottomRows(c) * right.bottomRows(c).transpose();
  }
  InjectAndReset(dx);
}

void Estimator::InjectAndReset(const VectorXd& dx) {
  Inject(dx);
  const int c = static_cast<int>(P_IC_.cols());
  // Reset (math.md §3.5): P ← G_r P G_rᵀ, G_r = blkdiag(..., I + ½[δθ]_×, ...) on the core
  // attitude and every clone's. The clones' rows of P_CC are transformed column by column (one pass
  // over the column-major storage instead of one strided pass per clone).
  const Matrix3d G_I = Matrix3d::Identity() + 0.5 * Skew(dx.segment<3>(I::kTheta));
  P_II_.middleRows<3>(I::kTheta) = G_I * P_II_.middleRows<3>(I::kTheta);
  P_II_.middleCols<3>(I::kTheta) = P_II_.middleCols<3>(I::kTheta) * G_I.transpose();
  P_II_ = (0.5 * (P_II_ + P_II_.transpose())).eval();
  if (c == 0) return;
  P_IC_.middleRows<3>(I::kTheta) = G_I * P_IC_.middleRows<3>(I::kTheta);
  std::vector<Matrix3d> G(num_clones());
  for (int j = 0; j < num_clones(); ++j) {
    G[j] = Matrix3d::Identity() + 0.5 * Skew(dx.segment<3>(I::Clone(j) + I::kCloneTheta));
  }
  auto theta = [](int j) { return I::Clone(j) + I::kCloneTheta - I::kCoreSize; };
  for (int j = 0; j < num_clones(); ++j) {
    P_IC_.middleCols<3>(theta(j)) = P_IC_.middleCols<3>(theta(j)) * G[j].transpose();
  }
  for (int k = 0; k < c; ++k) {
    auto column = P_CC_.col(k);
    for (int j = 0; j < num_clones(); ++j) {
      column.segment<3>(theta(j)) = G[j] * column.segment<3>(theta(j));
    }
  }
  for (int j = 0; j < num_clones(); ++j) {
    P_CC_.middleCols<3>(theta(j)) = P_CC_.middleCols<3>(theta(j)) * G[j].transpose();
  }
  for (int j = 0; j < c; ++j) {
    for (int i = j + 1; i < c; ++i) {
      const double v = 0.5 * (P_CC_(i, j) + P_CC_(j, i));
      P_CC_(i, j) = v;
      P_CC_(j, i) = v;
    }
  }
}

UpdateReport Estimator::Update(const std::vector<UpdateBlock>& blocks, double gate,
                               MeasurementKind kind) {
  MatrixXd P = Covariance();
  UpdateSolution sol = EkfUpdate(P, blocks, gate, x_.t_ns, kind, options_.covariance_form);
  if (sol.report.accepted) {
    SetCovariance(P);
    InjectAndReset(sol.dx);
  }
  return sol.report;
}

std::vector<UpdateReport> Estimator::RejectFix(const GpsFix& fix, const std::string& reason) const {
  UpdateReport rep;
  rep.t_ns = fix.t_ns;
  rep.kind = MeasurementKind::kGpsPosition;
  rep.dof = 3;
  rep.nis = std::numeric_limits<double>::quiet_NaN();
  rep.accepted = false;
  rep.reason = reason;
  return {rep};
}

std::vector<UpdateReport> Estimator::UpdateGps(const GpsFix& fix) {
  if (fix.t_ns < x_.t_ns) return RejectFix(fix, "fix older than the filter state");
  if (!fix.p_N.allFinite()) return RejectFix(fix, "non-finite position");
  if (const std::string bad = CheckCovariance(fix.R_p); !bad.empty()) return RejectFix(fix, bad);
  PropagateTo(fix.t_ns);

  const double p_gate = options_.gps.gate_probability;
  const int n = ErrorSize();
  std::vector<UpdateReport> reports;
  {
    // math.md (7.1): z = p + Rᵀ ℓ, H = [I | Rᵀ[ℓ]_× | 0].
    const Matrix3d R_NB = x_.R_BN().transpose();
    const Vector3d& l = options_.gps.lever_arm_B;
    MatrixXd H = MatrixXd::Zero(3, n);
    H.block<3, 3>(0, I::kP) = Matrix3d::Identity();
    H.block<3, 3>(0, I::kTheta) = R_NB * Skew(l);
    const VectorXd r = fix.p_N - (x_.p_NB + R_NB * l);
    const double gate =
        p_gate >= 1.0 ? std::numeric_limits<double>::infinity() : ChiSquareQuantile(p_gate, 3);
    UpdateReport rep = Update(H, r, fix.R_p, gate, MeasurementKind::kGpsPosition);
    rep.t_ns = fix.t_ns;
    reports.push_back(std::move(rep));
  }
  if (options_.gps.use_velocity && fix.v_N) {
    UpdateReport rep;
    const std::string bad = fix.v_N->allFinite() ? CheckCovariance(fix.R_v) : "non-finite velocity";
    if (!bad.empty()) {
      rep = RejectFix(fix, bad).front();
      rep.kind = MeasurementKind::kGpsVelocity;
    } else {
      // z_v = Rᵀ v_b: H = [0 | 0 | I | 0] for the world velocity error, and
      // H = [0 | Rᵀ[v_b]_× | Rᵀ | 0] for the body one (math.md §7.1).
      const Matrix3d R_NB = x_.R_BN().transpose();
      MatrixXd H = MatrixXd::Zero(3, n);
      if (options_.velocity_error_frame() == VelocityErrorFrame::kWorld) {
        H.block<3, 3>(0, I::kV) = Matrix3d::Identity();
      } else {
        H.block<3, 3>(0, I::kTheta) = R_NB * Skew(x_.v_B);
        H.block<3, 3>(0, I::kV) = R_NB;
      }
      const VectorXd r = *fix.v_N - R_NB * x_.v_B;
      const double gate =
          p_gate >= 1.0 ? std::numeric_limits<double>::infinity() : ChiSquareQuantile(p_gate, 3);
      rep = Update(H, r, fix.R_v, gate, MeasurementKind::kGpsVelocity);
      rep.t_ns = fix.t_ns;
    }
    reports.push_back(std::move(rep));
  }
  return reports;
}

EstimateSample MakeEstimateSample(const NominalState& x, const Matrix15d& P,
                                  VelocityErrorFrame frame) {
  EstimateSample s;
  s.t_ns = x.t_ns;
  s.p_NB = x.p_NB;
  s.q_BN = x.q_BN;
  const Matrix3d R_NB = x.R_BN().transpose();
  s.v_N = R_NB * x.v_B;
  s.beta_a = x.beta_a;
  s.beta_w = x.beta_w;
  s.P_p = P.block<3, 3>(I::kP, I::kP);
  s.P_theta = P.block<3, 3>(I::kTheta, I::kTheta);
  if (frame == VelocityErrorFrame::kWorld) {
    s.P_v_N = P.block<3, 3>(I::kV, I::kV);
  } else {
    // δv_N = Rᵀ[v_b]_× δθ + Rᵀ δv_b (math.md §3.4).
    Eigen::Matrix<double, 3, 6> J;
    J << R_NB * Skew(x.v_B), R_NB;
    const Eigen::Matrix<double, 6, 6> P_thv = P.block<6, 6>(I::kTheta, I::kTheta);
    s.P_v_N = J * P_thv * J.transpose();
  }
  s.sigma_beta_a = P.block<3, 3>(I::kBetaA, I::kBetaA).diagonal().cwiseSqrt();
  s.sigma_beta_w = P.block<3, 3>(I::kBetaW, I::kBetaW).diagonal().cwiseSqrt();
  s.has_covariance = true;
  return s;
}

EstimateSample Estimator::Snapshot() const {
  return MakeEstimateSample(x_, P_II_, options_.velocity_error_frame());
}

}  // namespace vigil
