#include "vigil/backend/batch_map.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <ceres/autodiff_cost_function.h>
#include <ceres/autodiff_manifold.h>
#include <ceres/ordered_groups.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <cmath>
#include <map>
#include <memory>

#include "vigil/backend/factors.h"
#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/estimator/propagation.h"

namespace vigil {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using namespace backend_detail;

void BatchMapOptions::Validate(const std::string& where) const {
  if (!std::isfinite(bias_segment_s)) {
    throw InputError(where + ".bias_segment_s must be finite");
  }
  if (min_observations < 2) throw InputError(where + ".min_observations must be at least 2");
  if (!(min_parallax_deg >= 0.0 && min_parallax_deg < 90.0)) {
    throw InputError(where + ".min_parallax_deg must be in [0, 90)");
  }
  if (max_iterations < 1) throw InputError(where + ".max_iterations must be at least 1");
  if (num_threads < 1) throw InputError(where + ".num_threads must be at least 1");
}

namespace {

/// Whitening S of a covariance C (Sᵀ S = C⁻¹): the inverse of its Cholesky factor.
template <int N>
Eigen::Matrix<double, N, N> Whitening(const Eigen::Matrix<double, N, N>& C,
                                      const std::string& what) {
  const Eigen::LLT<Eigen::Matrix<double, N, N>> llt(C);
  if (llt.info() != Eigen::Success || !C.allFinite()) {
    throw InputError(what + ": covariance not positive definite");
  }
  return llt.matrixL().solve(Eigen::Matrix<double, N, N>::Identity());
}

/// The state of an estimate, without its covariances.
EstimateSample StateOf(const EstimateSample& e) {
  EstimateSample n;
  n.t_ns = e.t_ns;
  n.p_NB = e.p_NB;
  n.q_BN = e.q_BN.normalized();
  n.v_N = e.v_N;
  n.beta_a = e.beta_a;
  n.beta_w = e.beta_w;
  n.has_covariance = false;
  return n;
}

NominalState ToNominal(const EstimateSample& n) {
  NominalState x;
  x.t_ns = n.t_ns;
  x.p_NB = n.p_NB;
  x.q_BN = n.q_BN;
  x.v_B = n.q_BN * n.v_N;
  x.beta_a = n.beta_a;
  x.beta_w = n.beta_w;
  return x;
}

/// The filter's nominal steps over imu[from..to] (trapezoidal input, as Estimator::Propagate).
/// With `Q`, also the process noise accumulated over the steps, Σ Φ Q_d Φᵀ from zero.
NominalState Integrate(NominalState x, const std::vector<ImuSample>& imu, std::size_t from,
                       std::size_t to, const Vector3d& g_N, const ImuNoise* noise, Matrix15d* Q) {
  if (Q) Q->setZero();
  for (std::size_t k = from + 1; k <= to; ++k) {
    const ImuStepInput u{0.5 * (imu[k - 1].w_B + imu[k].w_B) - x.beta_w,
                         0.5 * (imu[k - 1].a_B + imu[k].a_B) - x.beta_a,
                         ToSeconds(imu[k].t_ns - imu[k - 1].t_ns)};
    const NominalState next = PropagateNominal(x, u, g_N);
    if (Q) {
      const ErrorTransition phi =
          ComputeErrorTransition(x, next, u, g_N, VelocityErrorFrame::kWorld);
      PropagateCoreCovariance(
          phi, DiscreteProcessNoise(x, *noise, u.dt_s, VelocityErrorFrame::kWorld), *Q);
    }
    x = next;
    x.t_ns = imu[k].t_ns;
  }
  return x;
}

/// Index of the IMU sample nearest t_ns.
std::size_t NearestImu(const std::vector<TimeNs>& t, TimeNs t_ns) {
  const auto it = std::lower_bound(t.begin(), t.end(), t_ns);
  if (it == t.end()) return t.size() - 1;
  const std::size_t j = static_cast<std::size_t>(it - t.begin());
  if (j > 0 && t_ns - t[j - 1] < *it - t_ns) return j - 1;
  return j;
}

struct Observation {
  int node = 0;
  Eigen::Vector2d xn;
};

}  // namespace

BatchMapResult SolveBatchMap(const BatchMapInput& in, const BatchMapOptions& options) {
  options.Validate("batch_map");
  if (!in.imu || in.imu->size() < 2) throw InputError("batch map: fewer than two IMU samples");
  if (!in.initial || in.initial->empty()) throw InputError("batch map: no initial estimate");
  in.noise.Validate("batch_map.noise");
  in.camera.Validate("batch_map.camera");
  if (!(in.pixel_sigma_px > 0.0)) throw InputError("batch map: pixel sigma must be > 0");
  const std::vector<ImuSample>& imu = *in.imu;
  const std::vector<EstimateSample>& est = *in.initial;
  if (!est.front().has_covariance) {
    throw InputError("batch map: the initial estimate has no covariance for the prior");
  }
  std::vector<TimeNs> imu_t(imu.size());
  for (std::size_t k = 0; k < imu.size(); ++k) {
    imu_t[k] = imu[k].t_ns;
    if (k > 0 && imu_t[k] <= imu_t[k - 1]) {
      throw InputError("batch map: IMU timestamps not increasing at sample " + std::to_string(k));
    }
  }
  const TimeNs t_begin = std::max(est.front().t_ns, imu_t.front());
  const TimeNs t_end = std::min(est.back().t_ns, imu_t.back());

  BatchMapResult result;
  // Node IMU indices: the first estimate's, every frame's and every fix's (snapped).
  auto snap = [&](TimeNs t_ns) {
    const std::size_t k = NearestImu(imu_t, t_ns);
    if (imu_t[k] != t_ns) {
      ++result.snapped;
      result.snapped_max_s = std::max(result.snapped_max_s, std::abs(ToSeconds(imu_t[k] - t_ns)));
    }
    return k;
  };
  std::vector<std::size_t> node_imu{snap(t_begin)};
  const std::vector<CameraFrame> no_frames;
  const std::vector<CameraFrame>& frames = in.frames ? *in.frames : no_frames;
  for (const CameraFrame& f : frames) {
    if (f.t_ns >= t_begin && f.t_ns <= t_end && !f.features.empty())
      node_imu.push_back(snap(f.t_ns));
  }
  for (const GpsFix& g : in.gps) {
    if (g.t_ns >= t_begin && g.t_ns <= t_end) node_imu.push_back(snap(g.t_ns));
  }
  std::sort(node_imu.begin(), node_imu.end());
  node_imu.erase(std::unique(node_imu.begin(), node_imu.end()), node_imu.end());
  if (node_imu.size() < 2) throw InputError("batch map: fewer than two nodes (no frames or fixes)");
  const int n_nodes = static_cast<int>(node_imu.size());
  auto node_of = [&](TimeNs t_ns) {
    const std::size_t k = NearestImu(imu_t, t_ns);
    return static_cast<int>(std::lower_bound(node_imu.begin(), node_imu.end(), k) -
                            node_imu.begin());
  };

  // The initial guess: the filter's estimate at or before each node, stepped to the node.
  result.initial.reserve(n_nodes);
  for (const std::size_t k : node_imu) {
    const TimeNs t = imu_t[k];
    auto it = std::upper_bound(est.begin(), est.end(), t,
                               [](TimeNs a, const EstimateSample& e) { return a < e.t_ns; });
    const EstimateSample& e = *std::prev(it == est.begin() ? std::next(it) : it);
    EstimateSample n = StateOf(e);
    if (e.t_ns < t) {
      const std::size_t from = NearestImu(imu_t, e.t_ns);
      NominalState x = ToNominal(n);
      x = Integrate(x, imu, from, k, in.g_N, nullptr, nullptr);
      n.p_NB = x.p_NB, n.q_BN = x.q_BN, n.v_N = x.v_N();
    }
    n.t_ns = t;
    result.initial.push_back(n);
  }

  // Bias segments.
  const bool one_segment = options.bias_segment_s <= 0.0 || in.noise.accel_random_walk == 0.0 ||
                           in.noise.gyro_random_walk == 0.0;
  const TimeNs t0 = imu_t[node_imu.front()];
  std::vector<int> segment_of(n_nodes, 0);
  for (int i = 0; i < n_nodes; ++i) {
    segment_of[i] = one_segment ? 0
                                : static_cast<int>(std::floor(ToSeconds(imu_t[node_imu[i]] - t0) /
                                                              options.bias_segment_s));
  }
  // Renumber so that segments are consecutive (a gap between nodes can skip one).
  {
    int next = -1, last = -1;
    for (int& s : segment_of) {
      if (s != last) last = s, ++next;
      s = next;
    }
  }
  const int n_segments = segment_of.back() + 1;

  // Parameter storage.
  std::vector<std::array<double, 3>> p(n_nodes), v(n_nodes);
  std::vector<std::array<double, 4>> q(n_nodes);
  std::vector<std::array<double, 6>> b(n_segments);
  for (int i = 0; i < n_nodes; ++i) {
    const EstimateSample& n = result.initial[i];
    Eigen::Map<Vector3d>(p[i].data()) = n.p_NB;
    Eigen::Map<Vector3d>(v[i].data()) = n.v_N;
    Eigen::Map<Quaterniond>(q[i].data()) = n.q_BN;
    if (i == 0 || segment_of[i] != segment_of[i - 1]) {
      Eigen::Map<Vector3d>(b[segment_of[i]].data()) = n.beta_a;
      Eigen::Map<Vector3d>(b[segment_of[i]].data() + 3) = n.beta_w;
    }
  }

  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  auto manifold = std::make_unique<ceres::AutoDiffManifold<LeftQuaternionPlus, 4, 3>>();
  for (int i = 0; i < n_nodes; ++i) {
    problem.AddParameterBlock(p[i].data(), 3);
    problem.AddParameterBlock(q[i].data(), 4, manifold.get());
    problem.AddParameterBlock(v[i].data(), 3);
  }
  for (auto& bs : b) problem.AddParameterBlock(bs.data(), 6);

  // Prior at the first node: the filter's estimate there with its marginal covariances.
  {
    const EstimateSample& e0 = est.front();
    Matrix15d C = Matrix15d::Zero();
    C.block<3, 3>(0, 0) = e0.P_p;
    C.block<3, 3>(3, 3) = e0.P_theta;
    C.block<3, 3>(6, 6) = e0.P_v_N;
    C.block<3, 3>(9, 9) = e0.sigma_beta_a.cwiseAbs2().asDiagonal();
    C.block<3, 3>(12, 12) = e0.sigma_beta_w.cwiseAbs2().asDiagonal();
    auto* f = new StatePriorResidual;
    const EstimateSample& n0 = result.initial.front();
    f->p = n0.p_NB, f->q = n0.q_BN, f->v = n0.v_N;
    f->b << n0.beta_a, n0.beta_w;
    f->S = Whitening<15>(C, "batch map: the initial estimate's prior");
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<StatePriorResidual, 15, 3, 4, 3, 6>(f),
                             nullptr, p[0].data(), q[0].data(), v[0].data(), b[0].data());
  }

  // IMU factors, whitened by the process noise of the interval (the bias walk is its own factor).
  ImuNoise white = in.noise;
  white.accel_random_walk = 0.0;
  white.gyro_random_walk = 0.0;
  for (int i = 0; i + 1 < n_nodes; ++i) {
    auto* f = new ImuResidual;
    f->imu.assign(imu.begin() + static_cast<std::ptrdiff_t>(node_imu[i]),
                  imu.begin() + static_cast<std::ptrdiff_t>(node_imu[i + 1]) + 1);
    f->g_N = in.g_N;
    EstimateSample start = result.initial[i];
    start.beta_a = Eigen::Map<const Vector3d>(b[segment_of[i]].data());
    start.beta_w = Eigen::Map<const Vector3d>(b[segment_of[i]].data() + 3);
    Matrix15d Q;
    Integrate(ToNominal(start), imu, node_imu[i], node_imu[i + 1], in.g_N, &white, &Q);
    f->S = Whitening<9>(Eigen::Matrix<double, 9, 9>(Q.topLeftCorner<9, 9>()),
                        "batch map: IMU interval " + std::to_string(i));
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<ImuResidual, 9, 3, 4, 3, 6, 3, 4, 3>(f), nullptr,
        p[i].data(), q[i].data(), v[i].data(), b[segment_of[i]].data(), p[i + 1].data(),
        q[i + 1].data(), v[i + 1].data());
    ++result.imu_factors;
  }
  for (int s = 0; s + 1 < n_segments; ++s) {
    auto* f = new BiasWalkResidual;
    const double root_t = std::sqrt(options.bias_segment_s);
    f->w << Eigen::Vector3d::Constant(1.0 / (in.noise.accel_random_walk * root_t)),
        Eigen::Vector3d::Constant(1.0 / (in.noise.gyro_random_walk * root_t));
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BiasWalkResidual, 6, 6, 6>(f), nullptr,
                             b[s].data(), b[s + 1].data());
  }
  result.bias_segments = n_segments;

  // GPS fixes.
  for (const GpsFix& g : in.gps) {
    if (g.t_ns < t_begin || g.t_ns > t_end) continue;
    const int i = node_of(g.t_ns);
    auto* f = new PositionResidual<3>;
    f->offset_B = in.gps_lever_arm_B;
    f->z_N = g.p_N;
    f->S = Whitening<3>(Matrix3d(g.R_p),
                        "batch map: GPS fix at " + std::to_string(ToSeconds(g.t_ns)) + " s");
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PositionResidual<3>, 3, 3, 4>(f),
                             nullptr, p[i].data(), q[i].data());
    ++result.gps_fixes;
  }

  // Landmarks: every track seen often enough with parallax, initialised by linear
  // triangulation from the initial poses.
  const Camera camera(in.camera);
  const Matrix3d R_CB = camera.R_CB();
  const Vector3d p_BC = camera.p_BC();
  std::map<std::uint64_t, std::vector<Observation>> tracks;
  for (const CameraFrame& fr : frames) {
    if (fr.t_ns < t_begin || fr.t_ns > t_end) continue;
    const int i = node_of(fr.t_ns);
    for (const FeatureObservation& o : fr.features) {
      if (!o.xn.allFinite()) continue;
      tracks[o.id].push_back({i, o.xn});
    }
  }
  std::vector<std::array<double, 3>> landmarks;
  landmarks.reserve(tracks.size());
  std::vector<const std::vector<Observation>*> used;
  const double cos_min_parallax = std::cos(options.min_parallax_deg * M_PI / 180.0);
  for (const auto& [id, obs] : tracks) {
    (void)id;
    bool ok = static_cast<int>(obs.size()) >= options.min_observations;
    Matrix3d A = Matrix3d::Zero();
    Vector3d rhs = Vector3d::Zero();
    Vector3d first_ray = Vector3d::Zero();
    double min_cos = 1.0;
    for (std::size_t k = 0; ok && k < obs.size(); ++k) {
      const EstimateSample& n = result.initial[obs[k].node];
      const Matrix3d R_NB = n.q_BN.toRotationMatrix().transpose();
      const Vector3d c = n.p_NB + R_NB * p_BC;
      const Vector3d d = (R_NB * R_CB.transpose() * obs[k].xn.homogeneous()).normalized();
      if (k == 0) first_ray = d;
      min_cos = std::min(min_cos, first_ray.dot(d));
      const Matrix3d M = Matrix3d::Identity() - d * d.transpose();
      A += M;
      rhs += M * c;
    }
    ok = ok && min_cos <= cos_min_parallax;
    Vector3d l = Vector3d::Zero();
    if (ok) {
      l = A.ldlt().solve(rhs);
      ok = l.allFinite();
      for (std::size_t k = 0; ok && k < obs.size(); ++k) {
        const EstimateSample& n = result.initial[obs[k].node];
        ok = (R_CB * (n.q_BN * (l - n.p_NB) - p_BC)).z() > 1e-3;
      }
    }
    if (!ok) {
      ++result.landmarks_dropped;
      result.observations_dropped += static_cast<int>(obs.size());
      continue;
    }
    std::array<double, 3> a;
    Eigen::Map<Vector3d>(a.data()) = l;
    landmarks.push_back(a);
    used.push_back(&obs);
  }
  const double inv_sigma = in.camera.fx / in.pixel_sigma_px;
  for (std::size_t m = 0; m < landmarks.size(); ++m) {
    for (const Observation& o : *used[m]) {
      auto* f = new ReprojectionResidual;
      f->R_CB = R_CB, f->p_BC = p_BC, f->xn = o.xn, f->inv_sigma = inv_sigma;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 3, 4, 3>(f),
                               nullptr, p[o.node].data(), q[o.node].data(), landmarks[m].data());
      ++result.camera_observations;
    }
  }
  result.landmarks = static_cast<int>(landmarks.size());

  // Solve: landmarks are eliminated first (the Schur complement onto the states); without
  // landmarks (no camera) the states' normal equations directly.
  ceres::Solver::Options so;
  if (landmarks.empty()) {
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  } else {
    so.linear_solver_type = ceres::SPARSE_SCHUR;
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (auto& l : landmarks) ordering->AddElementToGroup(l.data(), 0);
    for (int i = 0; i < n_nodes; ++i) {
      ordering->AddElementToGroup(p[i].data(), 1);
      ordering->AddElementToGroup(q[i].data(), 1);
      ordering->AddElementToGroup(v[i].data(), 1);
    }
    for (auto& bs : b) ordering->AddElementToGroup(bs.data(), 1);
    so.linear_solver_ordering = ordering;
  }
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-10;
  so.gradient_tolerance = 1e-12;
  so.parameter_tolerance = 1e-10;
  so.num_threads = options.num_threads;
  so.logging_type = ceres::SILENT;
  // Gauss–Newton steps first (LM falls back to damping only when a step fails). The flight's
  // drift is a weak, long-wavelength mode of the chain of IMU factors; LM's default damping,
  // scaled by the stiff diagonal, held each step to a tenth of the way along it: 53 iterations
  // against 7 to the same optimum on tuning seed 1 (docs/benchmarks.md).
  so.initial_trust_region_radius = 1e16;
  std::string why;
  if (!so.IsValid(&why)) {  // Ceres without a sparse library
    if (landmarks.empty()) {
      so.linear_solver_type = ceres::DENSE_QR;
    } else {
      so.linear_solver_type = ceres::ITERATIVE_SCHUR;
      so.preconditioner_type = ceres::SCHUR_JACOBI;
    }
  }
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.residuals = summary.num_residuals_reduced;
  result.parameters = summary.num_effective_parameters_reduced;
  result.iterations = static_cast<int>(summary.iterations.size()) - 1;
  result.converged = summary.termination_type == ceres::CONVERGENCE;
  result.solve_s = summary.total_time_in_seconds;
  result.termination = summary.message;

  result.solution.resize(n_nodes);
  for (int i = 0; i < n_nodes; ++i) {
    EstimateSample& n = result.solution[i];
    n.has_covariance = false;
    n.t_ns = imu_t[node_imu[i]];
    n.p_NB = Eigen::Map<const Vector3d>(p[i].data());
    n.q_BN = Eigen::Map<const Quaterniond>(q[i].data()).normalized();
    n.v_N = Eigen::Map<const Vector3d>(v[i].data());
    n.beta_a = Eigen::Map<const Vector3d>(b[segment_of[i]].data());
    n.beta_w = Eigen::Map<const Vector3d>(b[segment_of[i]].data() + 3);
  }
  return result;
}

}  // namespace vigil
