#include "vigil/eval/metrics.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/so3.h"

namespace vigil {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Cumulative horizontal path length of the truth at each of its samples.
std::vector<double> CumulativePath(const std::vector<TruthSample>& truth,
                                   const Eigen::Vector3d& g_hat) {
  std::vector<double> D(truth.size(), 0.0);
  for (std::size_t i = 1; i < truth.size(); ++i) {
    D[i] = D[i - 1] + Horizontal(truth[i].p_NB - truth[i - 1].p_NB, g_hat).norm();
  }
  return D;
}

/// Index i with t_i <= t < t_{i+1} (i = last for t = t_last) and the fraction inside [t_i, t_i+1].
struct Bracket {
  std::size_t i;
  double frac;
};
Bracket Locate(const std::vector<TruthSample>& truth, TimeNs t_ns) {
  const auto it = std::upper_bound(truth.begin(), truth.end(), t_ns,
                                   [](TimeNs t, const TruthSample& s) { return t < s.t_ns; });
  const std::size_t i = static_cast<std::size_t>(it - truth.begin()) - 1;
  if (i + 1 >= truth.size()) return {i, 0.0};
  const double span = static_cast<double>(truth[i + 1].t_ns - truth[i].t_ns);
  return {i, static_cast<double>(t_ns - truth[i].t_ns) / span};
}

/// Path length of the truth at time t (t inside the truth's span).
double PathAt(const std::vector<TruthSample>& truth, const std::vector<double>& D,
              const Eigen::Vector3d& g_hat, TimeNs t_ns) {
  const Bracket b = Locate(truth, t_ns);
  if (b.frac == 0.0) return D[b.i];
  return D[b.i] + b.frac * Horizontal(truth[b.i + 1].p_NB - truth[b.i].p_NB, g_hat).norm();
}

void RequireTimeOrdered(const std::vector<TruthSample>& truth) {
  for (std::size_t i = 1; i < truth.size(); ++i) {
    if (truth[i].t_ns <= truth[i - 1].t_ns) {
      throw InputError("metrics: truth sample " + std::to_string(i) +
                       " is not later than the one before (t_ns " + std::to_string(truth[i].t_ns) +
                       ")");
    }
  }
}

double MeanOfFinite(const std::vector<double>& values) {
  double sum = 0.0;
  int n = 0;
  for (double v : values) {
    if (std::isfinite(v)) {
      sum += v;
      ++n;
    }
  }
  return n > 0 ? sum / n : kNaN;
}

}  // namespace

Eigen::Vector3d GravityDirection(const Eigen::Vector3d& g_N) {
  const double norm = g_N.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) {
    throw InputError("metrics: g_N must be a finite non-zero vector");
  }
  return g_N / norm;
}

Eigen::Vector3d Horizontal(const Eigen::Vector3d& v, const Eigen::Vector3d& g_hat) {
  return v - v.dot(g_hat) * g_hat;
}

double Nees(const Eigen::Vector3d& e, const Eigen::Matrix3d& P) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(0.5 * (P + P.transpose()));
  if (eig.info() != Eigen::Success) return kNaN;
  const Eigen::Vector3d& lambda = eig.eigenvalues();  // ascending
  if (!(lambda[0] > 1e-12 * lambda[2]) || !(lambda[0] > 0.0)) return kNaN;
  const Eigen::Vector3d u = eig.eigenvectors().transpose() * e;
  return (u.array().square() / lambda.array()).sum();
}

Eigen::Vector3d SqrtDiagonal(const Eigen::Matrix3d& P) {
  return P.diagonal().cwiseMax(0.0).cwiseSqrt();
}

Eigen::Vector3d HorizontalPart(const Eigen::Vector3d& v, const Eigen::Vector3d& g_N) {
  return Horizontal(v, GravityDirection(g_N));
}

ErrorSample ErrorAt(const EstimateSample& est, const Eigen::Vector3d& p_NB,
                    const Eigen::Vector3d& v_N, const Eigen::Quaterniond& q_BN, double d,
                    const Eigen::Vector3d& g_hat) {
  ErrorSample e;
  e.t_ns = est.t_ns;
  e.d_m = d;
  e.err_p_N = est.p_NB - p_NB;
  e.err_v_N = est.v_N - v_N;
  e.err_theta_B = AttitudeError(q_BN.normalized(), est.q_BN.normalized());
  e.e2d_m = Horizontal(e.err_p_N, g_hat).norm();
  e.drift_pct = d < 1e-9 ? kNaN : 100.0 * e.e2d_m / d;
  if (est.has_covariance) {
    e.sigma_p_N = SqrtDiagonal(est.P_p);
    e.sigma_v_N = SqrtDiagonal(est.P_v_N);
    e.sigma_theta_B = SqrtDiagonal(est.P_theta);
    e.nees_pos = Nees(e.err_p_N, est.P_p);
    e.nees_att = Nees(e.err_theta_B, est.P_theta);
  } else {
    e.sigma_p_N.setConstant(kNaN);
    e.sigma_v_N.setConstant(kNaN);
    e.sigma_theta_B.setConstant(kNaN);
    e.nees_pos = kNaN;
    e.nees_att = kNaN;
  }
  return e;
}

std::vector<ErrorSample> ComputeErrors(const std::vector<TruthSample>& truth,
                                       const std::vector<EstimateSample>& estimate,
                                       const Eigen::Vector3d& g_N) {
  const Eigen::Vector3d g_hat = GravityDirection(g_N);
  RequireTimeOrdered(truth);
  std::vector<ErrorSample> errors;
  if (truth.empty()) return errors;
  const std::vector<double> D = CumulativePath(truth, g_hat);
  errors.reserve(estimate.size());
  for (const EstimateSample& est : estimate) {
    if (est.t_ns < truth.front().t_ns || est.t_ns > truth.back().t_ns) continue;
    const Bracket b = Locate(truth, est.t_ns);
    const TruthSample& a = truth[b.i];
    Eigen::Vector3d p_NB = a.p_NB;
    Eigen::Vector3d v_N = a.v_N;
    Eigen::Quaterniond q_BN = a.q_BN;
    double d = D[b.i];
    if (b.frac > 0.0) {
      const TruthSample& c = truth[b.i + 1];
      p_NB = (1.0 - b.frac) * a.p_NB + b.frac * c.p_NB;
      v_N = (1.0 - b.frac) * a.v_N + b.frac * c.v_N;
      q_BN = a.q_BN.slerp(b.frac, c.q_BN);
      d += b.frac * Horizontal(c.p_NB - a.p_NB, g_hat).norm();
    }

    errors.push_back(ErrorAt(est, p_NB, v_N, q_BN, d, g_hat));
  }
  return errors;
}

Metrics ComputeMetrics(const std::vector<TruthSample>& truth,
                       const std::vector<EstimateSample>& estimate,
                       const std::vector<UpdateReport>& updates, const Eigen::Vector3d& g_N,
                       double gps_loss_t_s) {
  const Eigen::Vector3d g_hat = GravityDirection(g_N);
  const std::vector<ErrorSample> errors = ComputeErrors(truth, estimate, g_N);

  Metrics m;
  if (!truth.empty()) {
    m.flight_s = ToSeconds(truth.back().t_ns - truth.front().t_ns);
  } else if (!estimate.empty()) {
    m.flight_s = ToSeconds(estimate.back().t_ns - estimate.front().t_ns);
  }
  const std::vector<double> D = CumulativePath(truth, g_hat);
  m.distance_m = D.empty() ? kNaN : D.back();
  m.gps_loss_t_s = gps_loss_t_s;

  m.drift_pct_final = kNaN;
  m.drift_pct_from_gps_loss = kNaN;
  m.e2d_final_m = kNaN;
  m.e2d_max_m = kNaN;
  m.e3d_final_m = kNaN;
  m.ate_m = kNaN;
  m.rpe_100m_m = kNaN;
  if (!errors.empty()) {
    const ErrorSample& last = errors.back();
    m.drift_pct_final = last.drift_pct;
    m.e2d_final_m = last.e2d_m;
    m.e3d_final_m = last.err_p_N.norm();
    double e2d_max = 0.0;
    double sum_sq = 0.0;
    for (const ErrorSample& e : errors) {
      e2d_max = std::max(e2d_max, e.e2d_m);
      sum_sq += e.err_p_N.squaredNorm();
    }
    m.e2d_max_m = e2d_max;
    m.ate_m = std::sqrt(sum_sq / static_cast<double>(errors.size()));

    if (std::isfinite(gps_loss_t_s)) {
      const TimeNs t_loss = truth.front().t_ns + FromSeconds(gps_loss_t_s);
      if (t_loss >= truth.front().t_ns && t_loss < last.t_ns) {
        const double flown = last.d_m - PathAt(truth, D, g_hat, t_loss);
        if (flown >= 1e-9) m.drift_pct_from_gps_loss = 100.0 * last.e2d_m / flown;
      }
      double sq = 0.0;
      int n = 0;
      for (const ErrorSample& e : errors) {
        if (e.t_ns > t_loss) sq += e.e2d_m * e.e2d_m, ++n;
      }
      if (n > 0) m.e2d_rms_after_gps_loss_m = std::sqrt(sq / n);
    }

    // RPE per 100 m of path: two pointers over the (non-decreasing) path length.
    double rpe_sum = 0.0;
    int rpe_n = 0;
    std::size_t j = 0;
    for (std::size_t i = 0; i < errors.size(); ++i) {
      j = std::max(j, i + 1);
      while (j < errors.size() && errors[j].d_m - errors[i].d_m < 100.0) ++j;
      if (j >= errors.size()) break;
      rpe_sum += Horizontal(errors[j].err_p_N - errors[i].err_p_N, g_hat).norm();
      ++rpe_n;
    }
    if (rpe_n > 0) m.rpe_100m_m = rpe_sum / rpe_n;
  }

  std::vector<double> nees_pos, nees_att;
  nees_pos.reserve(errors.size());
  nees_att.reserve(errors.size());
  for (const ErrorSample& e : errors) {
    nees_pos.push_back(e.nees_pos);
    nees_att.push_back(e.nees_att);
  }
  m.nees_pos_mean = MeanOfFinite(nees_pos);
  m.nees_att_mean = MeanOfFinite(nees_att);

  std::vector<double> nis;
  for (const UpdateReport& u : updates) {
    if (u.kind == MeasurementKind::kZupt && u.accepted) ++m.zupt_updates;
    CountAirDataUpdate(u, m);
    if (u.kind != MeasurementKind::kGpsPosition) continue;
    if (u.accepted) {
      ++m.gps_fixes_accepted;
      nis.push_back(u.nis);
    } else {
      ++m.gps_fixes_rejected;
    }
  }
  m.nis_gps_mean = MeanOfFinite(nis);
  return m;
}

DriftSummary SummarizeDrift(const std::vector<double>& drift_pct) {
  DriftSummary s;
  s.runs = static_cast<int>(drift_pct.size());
  std::vector<double> finite;
  for (double v : drift_pct) {
    if (std::isfinite(v)) {
      finite.push_back(v);
    } else {
      ++s.non_finite;
    }
  }
  if (finite.empty()) {
    s.mean = s.median = s.worst = kNaN;
    return s;
  }
  std::sort(finite.begin(), finite.end());
  double sum = 0.0;
  for (double v : finite) sum += v;
  const std::size_t n = finite.size();
  s.mean = sum / static_cast<double>(n);
  s.median = n % 2 == 1 ? finite[n / 2] : 0.5 * (finite[n / 2 - 1] + finite[n / 2]);
  s.worst = finite.back();
  return s;
}

McNees MonteCarloNees(const std::vector<std::vector<ErrorSample>>& runs) {
  McNees mc;
  mc.lower = mc.upper = kNaN;
  mc.fraction_pos_inside = mc.fraction_att_inside = kNaN;
  mc.grand_mean_pos = mc.grand_mean_att = kNaN;
  if (runs.empty()) return mc;
  const ChiSquareBounds bounds = MeanChiSquareBounds(3.0, static_cast<int>(runs.size()));
  mc.lower = bounds.lower;
  mc.upper = bounds.upper;

  std::size_t n = runs.front().size();
  for (const auto& run : runs) n = std::min(n, run.size());
  if (n == 0) return mc;

  const TimeNs t0 = runs.front().front().t_ns;
  mc.t_s.resize(n);
  mc.nees_pos_mean.resize(n);
  mc.nees_att_mean.resize(n);
  const double inv_runs = 1.0 / static_cast<double>(runs.size());
  for (std::size_t k = 0; k < n; ++k) {
    mc.t_s[k] = ToSeconds(runs.front()[k].t_ns - t0);
    double sum_pos = 0.0, sum_att = 0.0;
    for (const auto& run : runs) {
      sum_pos += run[k].nees_pos;  // NaN propagates: the epoch then has no valid mean
      sum_att += run[k].nees_att;
    }
    mc.nees_pos_mean[k] = sum_pos * inv_runs;
    mc.nees_att_mean[k] = sum_att * inv_runs;
    if (!std::isfinite(mc.nees_pos_mean[k])) mc.nees_pos_mean[k] = kNaN;
    if (!std::isfinite(mc.nees_att_mean[k])) mc.nees_att_mean[k] = kNaN;
  }

  const auto inside_fraction = [&](const std::vector<double>& means) {
    int finite = 0, inside = 0;
    for (double v : means) {
      if (!std::isfinite(v)) continue;
      ++finite;
      if (v >= mc.lower && v <= mc.upper) ++inside;
    }
    return finite > 0 ? static_cast<double>(inside) / finite : kNaN;
  };
  mc.fraction_pos_inside = inside_fraction(mc.nees_pos_mean);
  mc.fraction_att_inside = inside_fraction(mc.nees_att_mean);
  mc.grand_mean_pos = MeanOfFinite(mc.nees_pos_mean);
  mc.grand_mean_att = MeanOfFinite(mc.nees_att_mean);
  return mc;
}

TruthSample InterpolateTruth(const std::vector<TruthSample>& truth, TimeNs t_ns) {
  // The truth comes from the user's files (a ground-truth CSV shorter than the sensor logs):
  // outside its span is bad input, not a broken invariant.
  if (truth.empty()) throw InputError("ground truth is empty");
  if (t_ns < truth.front().t_ns || t_ns > truth.back().t_ns) {
    throw InputError("ground truth covers " + std::to_string(truth.front().t_ns) + ".." +
                     std::to_string(truth.back().t_ns) + " ns; time " + std::to_string(t_ns) +
                     " ns is outside it");
  }
  const Bracket b = Locate(truth, t_ns);
  TruthSample s = truth[b.i];
  s.t_ns = t_ns;
  if (b.frac > 0.0) {
    const TruthSample& c = truth[b.i + 1];
    const double f = b.frac;
    s.p_NB = (1.0 - f) * s.p_NB + f * c.p_NB;
    s.v_N = (1.0 - f) * s.v_N + f * c.v_N;
    s.q_BN = s.q_BN.slerp(f, c.q_BN).normalized();
    s.beta_a = (1.0 - f) * s.beta_a + f * c.beta_a;
    s.beta_w = (1.0 - f) * s.beta_w + f * c.beta_w;
  }
  return s;
}

void CountAirDataUpdate(const UpdateReport& u, Metrics& m) {
  int* accepted = nullptr;
  int* rejected = nullptr;
  switch (u.kind) {
    case MeasurementKind::kBaro:
      accepted = &m.baro_updates_accepted, rejected = &m.baro_updates_rejected;
      break;
    case MeasurementKind::kAirspeed:
      accepted = &m.airspeed_updates_accepted, rejected = &m.airspeed_updates_rejected;
      break;
    case MeasurementKind::kMag:
      accepted = &m.mag_updates_accepted, rejected = &m.mag_updates_rejected;
      break;
    case MeasurementKind::kSideslip:
      accepted = &m.sideslip_updates_accepted, rejected = &m.sideslip_updates_rejected;
      break;
    case MeasurementKind::kMapPosition:
      if (!u.accepted) {
        ++m.map_fixes_rejected;
      } else if (std::isfinite(u.nis)) {
        ++m.map_fixes_accepted;
        m.map_nis_mean = m.map_fixes_accepted == 1
                             ? u.nis
                             : m.map_nis_mean + (u.nis - m.map_nis_mean) / m.map_fixes_accepted;
      }
      return;
    default:
      return;
  }
  if (!u.accepted) {
    ++*rejected;
  } else if (u.dof > 0) {
    ++*accepted;  // dof 0: the sample that brought its state in (no innovation)
  }
}

}  // namespace vigil
