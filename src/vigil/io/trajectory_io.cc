#include "vigil/io/trajectory_io.h"

#include <fmt/format.h>

#include "vigil/core/error.h"
#include "vigil/io/csv.h"
#include "vigil/io/io_util.h"

namespace vigil {

using io_detail::Num;

std::vector<PoseSample> ReadTum(const std::string& path) {
  // TUM is "t x y z qx qy qz qw"; writers such as OpenVINS append columns (covariances,
  // counters): the first eight are read and the rest ignored.
  const Table table = Table::Read(path, {Separator::kWhitespace, -1});
  if (table.rows() > 0 && table.columns() < 8) {
    throw InputError(table.Where(0) + ": a TUM pose needs 8 columns (t x y z qx qy qz qw), found " +
                     std::to_string(table.columns()));
  }
  std::vector<PoseSample> poses(table.rows());
  std::vector<TimeNs> t_ns(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    PoseSample& s = poses[r];
    s.t_ns = t_ns[r] = io_detail::ParseSecondsToNs(table.Text(r, 0), table.Where(r), 0);
    s.p_NB = {table.Double(r, 1), table.Double(r, 2), table.Double(r, 3)};
    const Eigen::Quaterniond q_NB =
        io_detail::CheckedUnitQuaternion(table.Double(r, 7), table.Double(r, 4), table.Double(r, 5),
                                         table.Double(r, 6), table.Where(r));
    s.q_BN = q_NB.conjugate();
  }
  RequireStrictlyIncreasing(table, t_ns);
  return poses;
}

const char* TumHeaderLine() {
  return "# t_s p_NB_x_m p_NB_y_m p_NB_z_m q_NB_x q_NB_y q_NB_z q_NB_w\n";
}

std::string TumLine(const PoseSample& s) {
  const Eigen::Quaterniond q_NB = s.q_BN.conjugate();
  return fmt::format("{} {:.6f} {:.6f} {:.6f} {:.9f} {:.9f} {:.9f} {:.9f}\n",
                     io_detail::SecondsText(s.t_ns), s.p_NB.x(), s.p_NB.y(), s.p_NB.z(), q_NB.x(),
                     q_NB.y(), q_NB.z(), q_NB.w());
}

void WriteTum(const std::string& path, const std::vector<PoseSample>& poses) {
  io_detail::OutputFile file(path);
  auto& out = file.stream();
  out << TumHeaderLine();
  for (const PoseSample& s : poses) out << TumLine(s);
  file.Close();
}

std::vector<TruthSample> ReadEurocGroundTruth(const std::string& path) {
  const Table table = Table::Read(path, {Separator::kComma, -1});
  if (table.columns() != 17 && table.columns() != 8) {
    throw InputError(table.Where(0) +
                     ": EuRoC ground truth needs 17 columns (or 8: time, "
                     "position, quaternion), found " +
                     std::to_string(table.columns()));
  }
  const bool full = table.columns() == 17;
  std::vector<TruthSample> truth(table.rows());
  std::vector<TimeNs> t_ns(table.rows());
  const auto vec = [&](std::size_t r, int c) {
    return Eigen::Vector3d(table.Double(r, c), table.Double(r, c + 1), table.Double(r, c + 2));
  };
  for (std::size_t r = 0; r < table.rows(); ++r) {
    TruthSample& s = truth[r];
    s.t_ns = t_ns[r] = table.Int64(r, 0);
    s.p_NB = vec(r, 1);
    // q_RS rotates body S coordinates into world R: it is q_NB (math.md §1.2).
    const Eigen::Quaterniond q_NB =
        io_detail::CheckedUnitQuaternion(table.Double(r, 4), table.Double(r, 5), table.Double(r, 6),
                                         table.Double(r, 7), table.Where(r));
    s.q_BN = q_NB.conjugate();
    if (full) {
      s.v_N = vec(r, 8);
      s.beta_w = vec(r, 11);
      s.beta_a = vec(r, 14);
    }
  }
  RequireStrictlyIncreasing(table, t_ns);
  if (!full) {
    std::vector<Eigen::Vector3d> p(truth.size());
    for (std::size_t i = 0; i < truth.size(); ++i) p[i] = truth[i].p_NB;
    const auto v = io_detail::CentralDifferenceVelocity(t_ns, p);
    for (std::size_t i = 0; i < truth.size(); ++i) truth[i].v_N = v[i];
  }
  return truth;
}

void WriteEurocGroundTruth(const std::string& path, const std::vector<TruthSample>& truth) {
  io_detail::OutputFile file(path);
  auto& out = file.stream();
  out << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
         "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
         "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
         "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n";
  for (const TruthSample& s : truth) {
    const Eigen::Quaterniond q_NB = s.q_BN.conjugate();
    out << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", s.t_ns,
                       Num(s.p_NB.x()), Num(s.p_NB.y()), Num(s.p_NB.z()), Num(q_NB.w()),
                       Num(q_NB.x()), Num(q_NB.y()), Num(q_NB.z()), Num(s.v_N.x()), Num(s.v_N.y()),
                       Num(s.v_N.z()), Num(s.beta_w.x()), Num(s.beta_w.y()), Num(s.beta_w.z()),
                       Num(s.beta_a.x()), Num(s.beta_a.y()), Num(s.beta_a.z()));
  }
  file.Close();
}

std::vector<PoseSample> ReadPoseFile(const std::string& path, TrajectoryFileFormat format) {
  if (format == TrajectoryFileFormat::kAuto) {
    format = io_detail::FirstDataLine(path).find(',') != std::string::npos
                 ? TrajectoryFileFormat::kEuroc
                 : TrajectoryFileFormat::kTum;
  }
  if (format == TrajectoryFileFormat::kTum) return ReadTum(path);
  const std::vector<TruthSample> truth = ReadEurocGroundTruth(path);
  std::vector<PoseSample> poses(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    poses[i] = {truth[i].t_ns, truth[i].p_NB, truth[i].q_BN};
  }
  return poses;
}

}  // namespace vigil
