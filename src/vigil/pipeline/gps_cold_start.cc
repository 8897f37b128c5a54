#include "vigil/pipeline/gps_cold_start.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "vigil/core/error.h"
#include "vigil/core/units.h"

namespace vigil {
namespace {

double Wrap(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

Eigen::Quaterniond QuaternionBn(double roll, double pitch, double yaw) {
  const Eigen::Quaterniond q_NB = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  return q_NB.conjugate().normalized();
}

}  // namespace

Eigen::Vector2d RollPitchFromSpecificForce(const Eigen::Vector3d& f_B, const Eigen::Vector3d& u_N,
                                           double yaw_rad) {
  // f̂ = Rx(φ)ᵀ Ry(θ)ᵀ ŵ with ŵ = Rz(ψ)ᵀ û: Ry moves ŵ's x component to f̂_x (the root near
  // level flight), then Rx turns the (y, z) part onto f̂'s.
  const Eigen::Vector3d f = f_B.normalized();
  const Eigen::Vector3d w =
      (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).inverse() * u_N).normalized();
  const double r = std::hypot(w.x(), w.z());
  const double beta = std::atan2(w.z(), w.x());
  const double pitch = Wrap(-std::acos(std::clamp(f.x() / std::max(r, 1e-12), -1.0, 1.0)) - beta);
  const double c = std::cos(pitch), s = std::sin(pitch);
  const Eigen::Vector3d w1(c * w.x() - s * w.z(), w.y(), s * w.x() + c * w.z());
  const double roll = Wrap(std::atan2(w1.z(), w1.y()) - std::atan2(f.z(), f.y()));
  return {roll, pitch};
}

GpsColdStart ColdStartFromGps(const Dataset& data, const GpsOutageMask& mask,
                              const InitialSigmas& configured, const GpsColdStartOptions& o) {
  const std::string what = "dataset '" + data.name + "': cold start from GPS: ";
  if (data.imu.size() < 2) throw InputError(what + "needs IMU samples");
  const std::vector<GpsFix>& gps = data.gps;
  for (std::size_t g = 0; g < gps.size(); ++g) {
    const GpsFix& fix = gps[g];
    if (mask.OutageAt(fix.t_ns) >= 0 || fix.t_ns < data.imu.front().t_ns) continue;
    // Velocity from the fix, else from the previous usable fix.
    std::optional<Eigen::Vector3d> v_N = fix.v_N;
    const GpsFix* prev = nullptr;
    if (g > 0 && mask.OutageAt(gps[g - 1].t_ns) < 0) prev = &gps[g - 1];
    if (!v_N && prev) v_N = (fix.p_N - prev->p_N) / ToSeconds(fix.t_ns - prev->t_ns);
    if (!v_N) continue;
    const Eigen::Vector3d down = data.g_N.normalized();
    const Eigen::Vector3d v_h = *v_N - down * down.dot(*v_N);
    if (v_h.norm() < o.min_ground_speed_mps) continue;
    if (!(data.g_N.x() == 0.0 && data.g_N.y() == 0.0 && data.g_N.z() > 0.0)) {
      throw InputError(what + "needs an NED world (g_N = [0, 0, g])");
    }
    // The first IMU sample at or after the fix.
    const auto it = std::lower_bound(data.imu.begin(), data.imu.end(), fix.t_ns,
                                     [](const ImuSample& s, TimeNs t) { return s.t_ns < t; });
    if (it == data.imu.end()) break;
    const std::size_t k = static_cast<std::size_t>(it - data.imu.begin());
    const TimeNs t0 = it->t_ns;
    // Specific force and GPS acceleration over the same interval: the mean f_B between the
    // previous fix and this one against the velocity difference of the two (a take-off run
    // accelerates at several m/s²; an instantaneous f_B against a differenced velocity would
    // read the mismatch as pitch). Without a previous fix: accel_average_s before, a_N = 0.
    const bool interval = prev && prev->v_N && fix.v_N;
    const TimeNs t_from = interval ? prev->t_ns : t0 - FromSeconds(o.accel_average_s);
    Eigen::Vector3d f_sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (std::size_t j = k + 1; j-- > 0;) {
      if (data.imu[j].t_ns < t_from) break;
      if (data.imu[j].t_ns > fix.t_ns) continue;
      f_sum += data.imu[j].a_B;
      ++n;
    }
    if (n == 0) continue;
    Eigen::Vector3d a_N = Eigen::Vector3d::Zero();
    if (interval) a_N = (*fix.v_N - *prev->v_N) / ToSeconds(fix.t_ns - prev->t_ns);
    const double yaw = std::atan2(v_h.y(), v_h.x());
    const Eigen::Vector2d rp = RollPitchFromSpecificForce(f_sum / n, a_N - data.g_N, yaw);

    GpsColdStart cs;
    cs.imu_index = k;
    cs.fix_t_ns = fix.t_ns;
    cs.x0.t_ns = t0;
    cs.x0.p_NB = fix.p_N + *v_N * ToSeconds(t0 - fix.t_ns);
    cs.x0.q_BN = QuaternionBn(rp.x(), rp.y(), yaw);
    cs.x0.v_B = cs.x0.q_BN.toRotationMatrix() * *v_N;
    cs.sigmas = configured;
    cs.sigmas.p_m = std::sqrt(fix.R_p.diagonal().maxCoeff());
    cs.sigmas.v_mps = o.velocity_sigma_mps;
    cs.sigmas.theta_deg = o.theta_sigma_deg;
    return cs;
  }
  throw InputError(what + "no GPS fix with a ground speed of at least " +
                   std::to_string(o.min_ground_speed_mps) +
                   " m/s (and a velocity) outside the outages");
}

}  // namespace vigil
