#include "vigil/eval/align.h"

#include <cmath>

#include "vigil/core/so3.h"
#include "vigil/eval/metrics.h"

namespace vigil {

PosYawAlignment FitPosYaw(const std::vector<TruthSample>& truth,
                          const std::vector<EstimateSample>& estimate, const Eigen::Vector3d& g_N) {
  PosYawAlignment a;
  if (truth.empty()) return a;
  std::vector<Eigen::Vector3d> pe, pt;
  for (const EstimateSample& e : estimate) {
    if (e.t_ns < truth.front().t_ns || e.t_ns > truth.back().t_ns || !e.p_NB.allFinite()) continue;
    pe.push_back(e.p_NB);
    pt.push_back(InterpolateTruth(truth, e.t_ns).p_NB);
  }
  a.samples = static_cast<int>(pe.size());
  if (pe.empty()) return a;
  Eigen::Vector3d me = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < pe.size(); ++i) me += pe[i], mt += pt[i];
  me /= static_cast<double>(pe.size());
  mt /= static_cast<double>(pe.size());
  // Yaw about the up axis: maximise Σ b·(R a) over the horizontal parts of the centred points.
  const Eigen::Vector3d up = -g_N.normalized();
  double s_cos = 0.0, s_sin = 0.0;
  for (std::size_t i = 0; i < pe.size(); ++i) {
    Eigen::Vector3d x = pe[i] - me, y = pt[i] - mt;
    x -= x.dot(up) * up;
    y -= y.dot(up) * up;
    s_cos += x.dot(y);
    s_sin += up.dot(x.cross(y));
  }
  const double yaw = (s_cos == 0.0 && s_sin == 0.0) ? 0.0 : std::atan2(s_sin, s_cos);
  a.R = Exp(yaw * up);
  a.t = mt - a.R * me;
  return a;
}

void ApplyPosYaw(const PosYawAlignment& a, std::vector<EstimateSample>& estimate) {
  const Eigen::Quaterniond q_align(a.R);
  for (EstimateSample& e : estimate) {
    e.p_NB = a.R * e.p_NB + a.t;
    e.v_N = a.R * e.v_N;
    // R_BN' = R_BN Rᵀ: the body sees the rotated world.
    e.q_BN = (e.q_BN * q_align.conjugate()).normalized();
    e.P_p = a.R * e.P_p * a.R.transpose();
    e.P_v_N = a.R * e.P_v_N * a.R.transpose();
  }
}

}  // namespace vigil
