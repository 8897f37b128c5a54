#include "vigil/triangulation/lost.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/projection.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Matrix23d = Eigen::Matrix<double, 2, 3>;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Beyond this κ(Λ) the solution has fewer than ~4 correct digits: not solvable in double.
constexpr double kMaxSolvableCondition = 1e12;
// A cross product smaller than this fraction of the product of the norms counts as zero.
constexpr double kParallelTolerance = 1e-12;

Vector3d Ray(const Vector2d& x_bar) { return Vector3d(x_bar.x(), x_bar.y(), 1.0); }

// ℓ = T^T x̄ (math.md (5.2)): non-unit LOS in N with ‖ℓ‖ = ρ / z.
Vector3d Los(const LostView& v) { return v.R_CN.transpose() * Ray(v.x_bar); }

// B = S [x̄]_× T, math.md (5.1).
Matrix23d BMatrix(const LostView& v) {
  Matrix23d S_skew;
  S_skew << 0.0, -1.0, v.x_bar.y(), 1.0, 0.0, -v.x_bar.x();
  return S_skew * v.R_CN;
}

bool ValidView(const LostView& v) {
  if (!v.r_N.allFinite() || !v.R_CN.allFinite() || !v.x_bar.allFinite()) return false;
  if (!(std::isfinite(v.sigma_n) && v.sigma_n > 0.0)) return false;
  return (v.R_CN.transpose() * v.R_CN - Matrix3d::Identity()).norm() < 1e-6 &&
         v.R_CN.determinant() > 0.0;
}

double AngleDeg(const Vector3d& a, const Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * kRadToDeg;
}

double MaxPairwiseParallaxDeg(const std::vector<Vector3d>& l_unit) {
  double best = 0.0;
  for (std::size_t i = 0; i < l_unit.size(); ++i) {
    for (std::size_t j = i + 1; j < l_unit.size(); ++j) {
      best = std::max(best, AngleDeg(l_unit[i], l_unit[j]));
    }
  }
  return best;
}

double Condition(const Matrix3d& Lambda) {
  const Eigen::SelfAdjointEigenSolver<Matrix3d> es(Lambda, Eigen::EigenvaluesOnly);
  const double lo = es.eigenvalues()(0);
  const double hi = es.eigenvalues()(2);
  if (!(lo > 0.0) || !std::isfinite(hi)) return kInf;
  return hi / lo;
}

// math.md §5.3: enough parallax, or a well-conditioned Λ.
bool GeometryAccepted(double max_parallax_deg, double condition, const LostOptions& options) {
  return max_parallax_deg > options.min_parallax_deg || condition < options.max_condition;
}

double Chi2Threshold(const LostOptions& options, int dof) {
  if (options.reprojection_probability >= 1.0) return kInf;
  return ChiSquareQuantile(options.reprojection_probability, dof);
}

// Fisher information of the reprojection model at p_N, Σ H_iᵀ H_i / σ_i², H_i = J_π T_i
// (math.md §5.2).
Matrix3d ReprojectionInformation(std::span<const LostView> views, const Vector3d& p_N) {
  Matrix3d F = Matrix3d::Zero();
  for (const LostView& v : views) {
    const Matrix23d H = NormalisedProjectionJacobian(v.R_CN * (p_N - v.r_N)) * v.R_CN;
    F += H.transpose() * H / (v.sigma_n * v.sigma_n);
  }
  return 0.5 * (F + F.transpose());
}

// Gauss–Newton on the reprojection error in inverse depth anchored at view 0 (math.md §5.3):
// p = r_0 + T_0^T [α, β, 1] / ρ. A step that raises the cost or puts the point behind a camera
// is not taken and ends the iteration. Returns the number of steps taken.
int RefineGaussNewton(std::span<const LostView> views, int max_steps, Vector3d* p_N) {
  const LostView& a = views[0];
  const Vector3d p_Ca = a.R_CN * (*p_N - a.r_N);
  if (!(p_Ca.z() > 0.0)) return 0;
  Vector3d theta(p_Ca.x() / p_Ca.z(), p_Ca.y() / p_Ca.z(), 1.0 / p_Ca.z());
  const auto point = [&](const Vector3d& th) {
    return Vector3d(a.r_N + a.R_CN.transpose() * Vector3d(th.x(), th.y(), 1.0) / th.z());
  };
  double cost = ReprojectionChi2(views, *p_N);
  int steps = 0;
  for (; steps < max_steps; ++steps) {
    const double rho = theta.z();
    Matrix3d J_p_theta;
    J_p_theta.col(0) = a.R_CN.transpose().col(0) / rho;
    J_p_theta.col(1) = a.R_CN.transpose().col(1) / rho;
    J_p_theta.col(2) = -a.R_CN.transpose() * Vector3d(theta.x(), theta.y(), 1.0) / (rho * rho);
    const Vector3d p = point(theta);
    Matrix3d H = Matrix3d::Zero();
    Vector3d g = Vector3d::Zero();
    for (const LostView& v : views) {
      const Vector3d p_C = v.R_CN * (p - v.r_N);
      const Vector2d e = (v.x_bar - p_C.head<2>() / p_C.z()) / v.sigma_n;
      const Matrix23d J_e_theta =
          -NormalisedProjectionJacobian(p_C) * v.R_CN * J_p_theta / v.sigma_n;
      H += J_e_theta.transpose() * J_e_theta;
      g += J_e_theta.transpose() * e;
    }
    const Eigen::LDLT<Matrix3d> ldlt(H);
    if (ldlt.info() != Eigen::Success) break;
    const Vector3d theta_new = theta - ldlt.solve(g);
    if (!theta_new.allFinite() || !(theta_new.z() > 0.0)) break;
    const double cost_new = ReprojectionChi2(views, point(theta_new));
    if (!(cost_new <= cost)) break;
    theta = theta_new;
    cost = cost_new;
  }
  *p_N = point(theta);
  return steps;
}

LostResult SolveBatch(std::span<const LostView> views, const LostOptions& options, bool weighted) {
  LostResult res;
  for (const LostView& v : views) {
    if (!ValidView(v)) return res;  // kInvalidInput
  }
  const int n = static_cast<int>(views.size());
  if (n < 2) {
    res.status = LostStatus::kTooFewViews;
    return res;
  }
  std::vector<Vector3d> l_unit;
  for (const LostView& v : views) l_unit.push_back(Los(v).normalized());
  res.max_parallax_deg = MaxPairwiseParallaxDeg(l_unit);

  std::vector<double> q(n, 1.0);
  if (weighted) {
    const std::vector<std::optional<double>> w = LostWeights(views);
    for (int i = 0; i < n; ++i) {
      if (!w[i]) {
        // No partner gives view i a depth: the rays are parallel (no parallax), or the view's
        // centre lies on every other ray.
        res.status = GeometryAccepted(res.max_parallax_deg, kInf, options)
                         ? LostStatus::kIllConditioned
                         : LostStatus::kLowParallax;
        return res;
      }
      q[i] = *w[i];
    }
  }

  // math.md (5.3) in coordinates relative to the first centre (keeps digits for large r_N).
  const Vector3d r_ref = views[0].r_N;
  Eigen::MatrixXd A(2 * n, 3);
  Eigen::VectorXd b(2 * n);
  for (int i = 0; i < n; ++i) {
    const Matrix23d qB = q[i] * BMatrix(views[i]);
    A.middleRows<2>(2 * i) = qB;
    b.segment<2>(2 * i) = qB * (views[i].r_N - r_ref);
  }
  res.num_views = n;
  res.Lambda = A.transpose() * A;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Vector3d s = svd.singularValues();
  res.condition = s(2) > 0.0 ? (s(0) / s(2)) * (s(0) / s(2)) : kInf;
  if (!GeometryAccepted(res.max_parallax_deg, res.condition, options)) {
    res.status = LostStatus::kLowParallax;
    return res;
  }
  if (!(res.condition < kMaxSolvableCondition)) {
    res.status = LostStatus::kIllConditioned;
    return res;
  }
  Vector3d p_N = r_ref + svd.solve(b);
  if (!p_N.allFinite()) {
    res.status = LostStatus::kIllConditioned;
    return res;
  }
  const Matrix3d V = svd.matrixV();
  Matrix3d P = V * s.cwiseAbs2().cwiseInverse().asDiagonal() * V.transpose();  // Λ⁻¹
  if (!weighted) {
    // First-order covariance of the unweighted estimator: residual i has covariance
    // σ_n,i² z_i² I_2 (math.md §5.1), so P = Λ_u⁻¹ (Σ σ² z² BᵀB) Λ_u⁻¹.
    Matrix3d C = Matrix3d::Zero();
    for (const LostView& v : views) {
      const double z = v.R_CN.row(2).dot(p_N - v.r_N);
      const Matrix23d B = BMatrix(v);
      C += (v.sigma_n * v.sigma_n * z * z) * B.transpose() * B;
    }
    P = P * C * P;
  }
  res.p_N = p_N;
  res.P = 0.5 * (P + P.transpose());
  res.Lambda =
      weighted ? Matrix3d(0.5 * (res.Lambda + res.Lambda.transpose())) : Matrix3d(res.P.inverse());

  const auto in_front = [&](const Vector3d& p) {
    return std::all_of(views.begin(), views.end(), [&](const LostView& v) {
      return v.R_CN.row(2).dot(p - v.r_N) > 0.0;  // z_k(p̂) > 0, math.md §5.3
    });
  };
  if (!in_front(res.p_N)) {
    res.status = LostStatus::kBehindCamera;
    return res;
  }
  if (options.refine_iterations > 0) {
    Vector3d p_refined = res.p_N;
    res.refine_iterations = RefineGaussNewton(views, options.refine_iterations, &p_refined);
    if (res.refine_iterations > 0 && in_front(p_refined)) {
      res.p_N = p_refined;
      res.Lambda = ReprojectionInformation(views, p_refined);
      res.P = res.Lambda.ldlt().solve(Matrix3d::Identity());
      res.P = 0.5 * (res.P + res.P.transpose());
    }
  }
  res.chi2 = ReprojectionChi2(views, res.p_N);
  res.dof = 2 * n - 3;
  res.status =
      res.chi2 > Chi2Threshold(options, res.dof) ? LostStatus::kReprojection : LostStatus::kOk;
  return res;
}

}  // namespace

const char* ToString(LostStatus status) {
  switch (status) {
    case LostStatus::kOk:
      return "ok";
    case LostStatus::kInvalidInput:
      return "invalid_input";
    case LostStatus::kTooFewViews:
      return "too_few_views";
    case LostStatus::kLowParallax:
      return "low_parallax";
    case LostStatus::kIllConditioned:
      return "ill_conditioned";
    case LostStatus::kBehindCamera:
      return "behind_camera";
    case LostStatus::kReprojection:
      return "reprojection";
  }
  return "unknown";
}

void LostOptions::Validate(const std::string& where) const {
  RequireInRange(min_parallax_deg, 0.0, 180.0, where, "min_parallax_deg");
  RequireNonNegative(max_condition, where, "max_condition");
  RequireInRange(reprojection_probability, 0.5, 1.0, where, "reprojection_probability");
  RequireInRange(refine_iterations, 0, 100, where, "refine_iterations");
  RequireInRange(reweight_iterations, 1, 100, where, "reweight_iterations");
}

std::optional<double> LawOfSinesInverseDepth(const LostView& view, const LostView& partner) {
  const Vector3d l_i = Los(view);
  const Vector3d l_j = Los(partner);
  const Vector3d d_ij = partner.r_N - view.r_N;
  const double c_ll = l_i.cross(l_j).norm();
  const double c_dl = d_ij.cross(l_j).norm();
  if (!(c_ll > kParallelTolerance * l_i.norm() * l_j.norm())) return std::nullopt;
  if (!(c_dl > kParallelTolerance * d_ij.norm() * l_j.norm())) return std::nullopt;
  return c_ll / c_dl;  // math.md (5.2)
}

std::vector<std::optional<double>> LostWeights(std::span<const LostView> views) {
  const std::size_t n = views.size();
  std::vector<Vector3d> l(n);
  for (std::size_t i = 0; i < n; ++i) l[i] = Los(views[i]);
  std::vector<std::optional<double>> q(n);
  for (std::size_t i = 0; i < n; ++i) {
    double best_sine = -1.0;
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const Vector3d d_ij = views[j].r_N - views[i].r_N;
      const double c_dl = d_ij.cross(l[j]).norm();
      const double c_ll = l[i].cross(l[j]).norm();
      if (!(c_ll > kParallelTolerance * l[i].norm() * l[j].norm())) continue;
      if (!(c_dl > kParallelTolerance * d_ij.norm() * l[j].norm())) continue;
      // The weight's relative error is ≈ σ_n (2 / sin∠(ℓ_i, ℓ_j) + 1 / sin∠(d_ij, ℓ_j)): rank by
      // the smaller of the two sines. For a nadir camera every baseline–LOS sine is ≈ 1, and the
      // parallax sine makes the first or last view the partner (math.md §5.2).
      const double sine =
          std::min(c_dl / (d_ij.norm() * l[j].norm()), c_ll / (l[i].norm() * l[j].norm()));
      if (sine > best_sine) {
        best_sine = sine;
        q[i] = (c_ll / c_dl) / views[i].sigma_n;
      }
    }
  }
  return q;
}

LostResult TriangulateLost(std::span<const LostView> views, const LostOptions& options) {
  return SolveBatch(views, options, true);
}

LostResult TriangulateUnweighted(std::span<const LostView> views, const LostOptions& options) {
  return SolveBatch(views, options, false);
}

double ReprojectionChi2(std::span<const LostView> views, const Vector3d& p_N) {
  double chi2 = 0.0;
  for (const LostView& v : views) {
    const Vector3d p_C = v.R_CN * (p_N - v.r_N);
    if (!(p_C.z() > 0.0)) return kInf;
    chi2 += (v.x_bar - p_C.head<2>() / p_C.z()).squaredNorm() / (v.sigma_n * v.sigma_n);
  }
  return chi2;
}

// ---------------------------------------------------------------------------------------------
// Recursive LOST, math.md (5.4).

RecursiveLost::RecursiveLost(const LostOptions& options) : options_(options) {
  options_.Validate("lost");
  strategy_ = options_.recursive_weights;
}

RecursiveLost::ViewRecord RecursiveLost::MakeRecord(const LostView& view, int id) const {
  ViewRecord r;
  r.id = id;
  Matrix23d J_x;
  J_x << 1.0, 0.0, -view.x_bar.x(), 0.0, 1.0, -view.x_bar.y();
  r.J = J_x * view.R_CN;
  r.M = r.J.transpose() * r.J;
  r.d = view.r_N - r_ref_;
  r.t3 = view.R_CN.row(2).transpose();
  r.l_unit = Los(view).normalized();
  r.sigma_n = view.sigma_n;
  return r;
}

void RecursiveLost::Insert(const ViewRecord& record) {
  const double q2 = record.q * record.q;
  Lambda_ += q2 * record.M;
  eta_ += q2 * record.M * record.d;
  views_.push_back(record);
}

std::optional<int> RecursiveLost::AddView(const LostView& view) {
  if (!ValidView(view)) return std::nullopt;
  const int id = next_id_;
  if (strategy_ == LostWeightStrategy::kStats) {
    if (views_.empty()) r_ref_ = view.r_N;
    views_.push_back(MakeRecord(view, id));
    ++next_id_;
    return id;
  }
  if (!anchor_) {
    anchor_ = view;
    r_ref_ = view.r_N;
    pending_anchor_ = MakeRecord(view, id);
    ++next_id_;
    return id;
  }
  std::optional<double> q;
  if (strategy_ == LostWeightStrategy::kEstimate && estimate_ok_) {
    const double z = view.R_CN.row(2).dot(p_prev_ - view.r_N);
    if (z > 0.0) q = 1.0 / (view.sigma_n * z);  // math.md §5.3 strategy 2
  }
  if (!q) {
    const std::optional<double> inv_z = LawOfSinesInverseDepth(view, *anchor_);  // partner a
    if (inv_z) q = *inv_z / view.sigma_n;
  }
  if (!q) return std::nullopt;
  if (pending_anchor_) {
    // The anchor enters with the first view that gives it a weight (partner = that view).
    const std::optional<double> inv_z_a = LawOfSinesInverseDepth(*anchor_, view);
    if (!inv_z_a) return std::nullopt;
    ViewRecord a = *pending_anchor_;
    a.q = *inv_z_a / a.sigma_n;
    Insert(a);
    pending_anchor_.reset();
  }
  ViewRecord record = MakeRecord(view, id);
  record.q = *q;
  Insert(record);
  max_parallax_deg_ = std::max(max_parallax_deg_, AngleDeg(views_.front().l_unit, record.l_unit));
  ++next_id_;
  if (strategy_ == LostWeightStrategy::kEstimate) {
    const LostResult res = Estimate();
    estimate_ok_ = res.ok();
    if (estimate_ok_) p_prev_ = res.p_N;
  }
  return id;
}

bool RecursiveLost::RemoveView(int id) {
  if (strategy_ != LostWeightStrategy::kStats) return false;
  const auto it =
      std::find_if(views_.begin(), views_.end(), [id](const ViewRecord& r) { return r.id == id; });
  if (it == views_.end()) return false;
  views_.erase(it);
  return true;
}

LostResult RecursiveLost::Finish(const Matrix3d& Lambda, const Vector3d& eta,
                                 double max_parallax_deg, const std::vector<double>& q) const {
  LostResult res;
  const int n = static_cast<int>(views_.size());
  res.num_views = n;
  res.max_parallax_deg = max_parallax_deg;
  res.Lambda = 0.5 * (Lambda + Lambda.transpose());
  res.condition = Condition(res.Lambda);
  if (!GeometryAccepted(max_parallax_deg, res.condition, options_)) {
    res.status = LostStatus::kLowParallax;
    return res;
  }
  if (!(res.condition < kMaxSolvableCondition)) {
    res.status = LostStatus::kIllConditioned;
    return res;
  }
  const Eigen::LDLT<Matrix3d> ldlt(res.Lambda);
  const Vector3d d = ldlt.solve(eta);  // p̂ - r_ref, math.md (5.4)
  if (ldlt.info() != Eigen::Success || !d.allFinite()) {
    res.status = LostStatus::kIllConditioned;
    return res;
  }
  res.p_N = r_ref_ + d;
  res.P = ldlt.solve(Matrix3d::Identity());
  res.P = 0.5 * (res.P + res.P.transpose());
  double chi2 = 0.0;
  for (int k = 0; k < n; ++k) {
    const ViewRecord& r = views_[k];
    const Vector3d e = d - r.d;  // p̂ - r_k
    if (!(r.t3.dot(e) > 0.0)) {
      res.status = LostStatus::kBehindCamera;
      return res;
    }
    chi2 += q[k] * q[k] * (r.J * e).squaredNorm();  // q_k² ‖B_k (p̂ - r_k)‖²
  }
  res.chi2 = chi2;
  res.dof = 2 * n - 3;
  res.status =
      chi2 > Chi2Threshold(options_, res.dof) ? LostStatus::kReprojection : LostStatus::kOk;
  return res;
}

LostResult RecursiveLost::Estimate() const {
  const int n = static_cast<int>(views_.size());
  if (n < 2) {
    LostResult res;
    res.status = LostStatus::kTooFewViews;
    res.num_views = n;
    return res;
  }
  if (strategy_ != LostWeightStrategy::kStats) {
    std::vector<double> q;
    for (const ViewRecord& r : views_) q.push_back(r.q);
    return Finish(Lambda_, eta_, max_parallax_deg_, q);
  }
  // Stats: start unweighted (q_k = 1/σ_k), then re-weight with q_k = 1/(σ_k z_k(p̂)) until the
  // weights stop changing (math.md §5.3 strategy 3).
  std::vector<Vector3d> l_unit;
  for (const ViewRecord& r : views_) l_unit.push_back(r.l_unit);
  const double parallax = MaxPairwiseParallaxDeg(l_unit);
  std::vector<double> q(n);
  for (int k = 0; k < n; ++k) q[k] = 1.0 / views_[k].sigma_n;
  const auto build = [&](Matrix3d* Lambda, Vector3d* eta) {
    Lambda->setZero();
    eta->setZero();
    for (int k = 0; k < n; ++k) {
      const double q2 = q[k] * q[k];
      *Lambda += q2 * views_[k].M;
      *eta += q2 * views_[k].M * views_[k].d;
    }
  };
  Matrix3d Lambda;
  Vector3d eta;
  build(&Lambda, &eta);
  for (int pass = 0; pass < options_.reweight_iterations; ++pass) {
    const Eigen::LDLT<Matrix3d> ldlt(Lambda);
    const Vector3d d = ldlt.solve(eta);
    if (ldlt.info() != Eigen::Success || !d.allFinite()) break;  // Finish reports it
    double max_change = 0.0;
    bool in_front = true;
    std::vector<double> q_new(n);
    for (int k = 0; k < n; ++k) {
      const double z = views_[k].t3.dot(d - views_[k].d);
      if (!(z > 0.0)) {
        in_front = false;
        break;
      }
      q_new[k] = 1.0 / (views_[k].sigma_n * z);
      max_change = std::max(max_change, std::abs(q_new[k] / q[k] - 1.0));
    }
    if (!in_front) break;  // keep the last weights; Finish reports kBehindCamera
    q = q_new;
    build(&Lambda, &eta);
    if (max_change < 1e-12) break;
  }
  return Finish(Lambda, eta, parallax, q);
}

}  // namespace vigil
