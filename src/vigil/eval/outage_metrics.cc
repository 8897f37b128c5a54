#include "vigil/eval/outage_metrics.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include "vigil/core/error.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"

namespace vigil {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

double ParseNumber(const std::string& text, const std::string& key, const std::string& item) {
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v)) {
    throw InputError(key + ": '" + item +
                     "' is not START_S:LENGTH_S (seconds from the first IMU "
                     "sample, e.g. 300:60)");
  }
  return v;
}

Eigen::Vector3d Horizontal(const Eigen::Vector3d& v, const Eigen::Vector3d& down) {
  return v - down * down.dot(v);
}

}  // namespace

std::vector<GpsOutage> ParseGpsOutages(const std::string& spec, const std::string& key) {
  std::vector<GpsOutage> out;
  if (spec.empty()) return out;
  std::size_t begin = 0;
  while (begin <= spec.size()) {
    std::size_t end = spec.find(',', begin);
    if (end == std::string::npos) end = spec.size();
    const std::string item = spec.substr(begin, end - begin);
    const std::size_t colon = item.find(':');
    if (colon == std::string::npos) {
      throw InputError(key + ": '" + item + "' is not START_S:LENGTH_S (e.g. 300:60)");
    }
    GpsOutage o{ParseNumber(item.substr(0, colon), key, item),
                ParseNumber(item.substr(colon + 1), key, item)};
    if (o.start_s < 0.0) throw InputError(key + ": '" + item + "': start must be >= 0 s");
    if (o.length_s <= 0.0) throw InputError(key + ": '" + item + "': length must be > 0 s");
    if (o.start_s + o.length_s > kMaxConfigSeconds) {
      throw InputError(key + ": '" + item + "': ends after " + std::to_string(kMaxConfigSeconds) +
                       " s");
    }
    if (!out.empty() && o.start_s < out.back().start_s + out.back().length_s) {
      throw InputError(key + ": '" + item +
                       "' starts before the previous outage ends (give them in time order, "
                       "without overlap)");
    }
    out.push_back(o);
    begin = end + 1;
  }
  return out;
}

GpsOutageMask::GpsOutageMask(const std::vector<GpsOutage>& outages, TimeNs t0_ns)
    : outages_(outages) {
  for (const GpsOutage& o : outages) {
    begin_ns_.push_back(t0_ns + FromSeconds(o.start_s));
    end_ns_.push_back(t0_ns + FromSeconds(o.start_s + o.length_s));
  }
}

int GpsOutageMask::OutageAt(TimeNs t_ns) const {
  for (std::size_t i = 0; i < begin_ns_.size(); ++i) {
    if (t_ns >= begin_ns_[i] && t_ns < end_ns_[i]) return static_cast<int>(i);
  }
  return -1;
}

OutageEvaluator::OutageEvaluator(const GpsOutageMask& mask, const Eigen::Vector3d& g_N)
    : g_N_(g_N.normalized()) {
  const std::size_t n = mask.size();
  for (const GpsOutage& o : mask.outages()) {
    m_.start_s.push_back(o.start_s);
    m_.length_s.push_back(o.length_s);
  }
  m_.fixes_masked.assign(n, 0);
  m_.fixes_compared.assign(n, 0);
  m_.e2d_max_m.assign(n, kNan);
  m_.e2d_end_m.assign(n, kNan);
}

void OutageEvaluator::AddMaskedFix(int outage, const GpsFix& fix) {
  VIGIL_CHECK(outage >= 0 && static_cast<std::size_t>(outage) < m_.start_s.size(),
              "outage index out of range");
  ++m_.fixes_masked[static_cast<std::size_t>(outage)];
  pending_.push_back({outage, fix.t_ns, fix.p_N});
}

void OutageEvaluator::Compare(const Pending& fix, const Eigen::Vector3d& p_est) {
  const auto i = static_cast<std::size_t>(fix.outage);
  const double e2d = Horizontal(p_est - fix.p_N, g_N_).norm();
  ++m_.fixes_compared[i];
  m_.e2d_max_m[i] = std::isnan(m_.e2d_max_m[i]) ? e2d : std::max(m_.e2d_max_m[i], e2d);
  m_.e2d_end_m[i] = e2d;  // fixes come in time order: the last one compared is the end
}

void OutageEvaluator::AddEstimate(TimeNs t_ns, const Eigen::Vector3d& p_N) {
  std::size_t kept = 0;
  for (const Pending& f : pending_) {
    if (f.t_ns > t_ns) {
      pending_[kept++] = f;
      continue;
    }
    if (have_last_ && last_t_ns_ <= f.t_ns && t_ns > last_t_ns_) {
      const double a =
          static_cast<double>(f.t_ns - last_t_ns_) / static_cast<double>(t_ns - last_t_ns_);
      Compare(f, last_p_N_ + a * (p_N - last_p_N_));
    } else if (f.t_ns == t_ns || !have_last_) {
      // At the sample itself, or a fix older than the first estimate: the nearest sample.
      Compare(f, p_N);
    } else {
      // A fix handed over after a later sample (delivered late): the nearest sample kept.
      Compare(f, last_p_N_);
    }
  }
  pending_.resize(kept);
  have_last_ = true;
  last_t_ns_ = t_ns;
  last_p_N_ = p_N;
}

OutageMetrics OutageEvaluator::Result() const { return m_; }

OnboardComparator::OnboardComparator(const std::vector<TruthSample>& solution,
                                     const Eigen::Vector3d& g_N)
    : solution_(&solution), down_(g_N.normalized()) {}

bool OnboardComparator::Compare(TimeNs t_ns, const Eigen::Vector3d& p_N, std::size_t* ia,
                                double* u_out) {
  const std::vector<TruthSample>& s = *solution_;
  if (s.size() < 2 || t_ns < s.front().t_ns || t_ns > s.back().t_ns) return false;
  while (next_ + 1 < s.size() && s[next_ + 1].t_ns < t_ns) ++next_;
  const TruthSample& a = s[next_];
  const TruthSample& b = s[std::min(next_ + 1, s.size() - 1)];
  const double u = std::clamp(
      b.t_ns > a.t_ns ? static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns)
                      : 0.0,
      0.0, 1.0);
  const Eigen::Vector3d d = p_N - (a.p_NB + u * (b.p_NB - a.p_NB));
  const double v = down_.dot(d);
  sum_v2_ += v * v;
  sum_h2_ += (d - v * down_).squaredNorm();
  ++n_;
  *ia = next_;
  *u_out = u;
  return true;
}

void OnboardComparator::AddEstimate(TimeNs t_ns, const Eigen::Vector3d& p_N) {
  std::size_t a = 0;
  double u = 0.0;
  Compare(t_ns, p_N, &a, &u);
}

void OnboardComparator::AddEstimate(TimeNs t_ns, const Eigen::Vector3d& p_N,
                                    const Eigen::Quaterniond& q_BN) {
  std::size_t ia = 0;
  double u = 0.0;
  if (!Compare(t_ns, p_N, &ia, &u)) return;
  const std::vector<TruthSample>& s = *solution_;
  const Eigen::Quaterniond q_ref =
      s[ia].q_BN.slerp(u, s[std::min(ia + 1, s.size() - 1)].q_BN).normalized();
  // Heading about down: the angle from the solution's horizontal x axis to the estimate's.
  auto horizontal_x = [&](const Eigen::Quaterniond& q) {
    const Eigen::Vector3d x = q.conjugate() * Eigen::Vector3d::UnitX();  // body x in N
    return Eigen::Vector3d(x - down_.dot(x) * down_);
  };
  const Eigen::Vector3d x_ref = horizontal_x(q_ref), x_est = horizontal_x(q_BN);
  if (x_ref.norm() < 1e-6 || x_est.norm() < 1e-6) return;  // pointing along gravity
  const double yaw = std::atan2(down_.dot(x_ref.cross(x_est)), x_ref.dot(x_est)) * kRadToDeg;
  sum_yaw_ += yaw;
  sum_yaw2_ += yaw * yaw;
  ++n_yaw_;
}

OnboardComparison OnboardComparator::Result() const {
  OnboardComparison c;
  c.samples = n_;
  c.rms_h_m = n_ > 0 ? std::sqrt(sum_h2_ / n_) : kNan;
  c.rms_v_m = n_ > 0 ? std::sqrt(sum_v2_ / n_) : kNan;
  c.rms_yaw_deg = n_yaw_ > 0 ? std::sqrt(sum_yaw2_ / n_yaw_) : kNan;
  c.mean_yaw_deg = n_yaw_ > 0 ? sum_yaw_ / n_yaw_ : kNan;
  return c;
}

}  // namespace vigil
