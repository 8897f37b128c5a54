// vigil.Navigator: the streaming Navigator (navigator/navigator.h) driven from Python, sample by
// sample, as an autopilot's companion computer would. Its outputs are buffered in C++ and drained
// by the caller (no Python callback runs inside a push: no GIL re-entry, and a push costs what
// the filter costs). No camera (frames need a calibration and a front end) and no integrity
// gate: every GPS fix goes to the filter's own χ² gate.
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bindings.h"
#include "vigil/core/enum_names.h"
#include "vigil/core/error.h"
#include "vigil/navigator/navigator.h"

namespace vigil::python {
namespace {

struct StatusChange {
  NavStatus status = NavStatus::kInitialising;
  TimeNs t_ns = 0;
  std::string cause;
};

/// Holds what the navigator hands out until Python drains it. Outputs beyond `max_outputs`
/// push out the oldest (counted), so that a caller who never drains holds bounded memory.
class BufferSink : public NavigatorSink {
 public:
  explicit BufferSink(std::size_t max_outputs) : max_outputs_(max_outputs) {}

  void OnEstimate(const NavOutput& out) override {
    latest_ = out;
    if (max_outputs_ == 0) return;
    if (outputs_.size() >= max_outputs_) {
      outputs_.pop_front();
      ++dropped_;
    }
    outputs_.push_back(out);
  }
  void OnUpdate(const UpdateReport& report) override { updates_.push_back(report); }
  void OnRefusal(const Refusal& refusal) override { refusals_.push_back(refusal); }
  void OnStatus(NavStatus status, TimeNs t_ns, const std::string& cause) override {
    statuses_.push_back({status, t_ns, cause});
  }

  template <class T>
  static std::vector<T> Take(std::vector<T>& v) {
    std::vector<T> out;
    out.swap(v);
    return out;
  }
  std::vector<NavOutput> TakeOutputs() {
    std::vector<NavOutput> out(outputs_.begin(), outputs_.end());
    outputs_.clear();
    return out;
  }

  std::deque<NavOutput> outputs_;
  std::vector<UpdateReport> updates_;
  std::vector<Refusal> refusals_;
  std::vector<StatusChange> statuses_;
  std::optional<NavOutput> latest_;
  std::size_t max_outputs_;
  std::int64_t dropped_ = 0;
};

/// The Navigator with its sink (the sink must outlive it, hence one object).
class PyNavigator {
 public:
  PyNavigator(const Config& config, std::size_t max_outputs)
      : sink_(max_outputs),
        nav_(config.navigator, config.estimator, config.estimator.imu_noise, std::nullopt,
             /*pixel_sigma_px=*/0.7, &sink_, nullptr) {}

  Navigator& nav() { return nav_; }
  const Navigator& nav() const { return nav_; }
  BufferSink& sink() { return sink_; }
  const BufferSink& sink() const { return sink_; }

 private:
  BufferSink sink_;
  Navigator nav_;
};

py::dict AirDict(const NavigatorStats::AirSensor& a) {
  py::dict d;
  d["pushed"] = a.pushed;
  d["refused"] = a.refused;
  d["decimated"] = a.decimated;
  d["before_start"] = a.before_start;
  d["below_range"] = a.below_range;
  d["awaiting_orientation"] = a.awaiting_orientation;
  d["awaiting_attitude"] = a.awaiting_attitude;
  return d;
}

py::dict StatsDict(const NavigatorStats& s) {
  py::dict d;
  d["imu_pushed"] = s.imu_pushed;
  d["gps_pushed"] = s.gps_pushed;
  d["frames_pushed"] = s.frames_pushed;
  d["imu_refused"] = s.imu_refused;
  d["gps_refused"] = s.gps_refused;
  d["frames_refused"] = s.frames_refused;
  d["late_fused"] = s.late_fused;
  d["imu_gaps_bridged"] = s.imu_gaps_bridged;
  d["restarts"] = s.restarts;
  d["gps_reinits"] = s.gps_reinits;
  d["camera_frames"] = s.camera_frames;
  d["zupt_updates"] = s.zupt_updates;
  d["baro"] = AirDict(s.baro);
  d["airspeed"] = AirDict(s.airspeed);
  d["mag"] = AirDict(s.mag);
  d["mag_axes"] = s.mag_axes;
  d["mag_axes_decided_ns"] = s.mag_axes_decided_ns;
  d["map_pushed"] = s.map_pushed;
  d["map_refused"] = s.map_refused;
  d["map_not_fused"] = s.map_not_fused;
  return d;
}

}  // namespace

void BindNavigator(py::module_& m) {
  py::class_<NavOutput>(m, "NavOutput", R"doc(
The navigation output at one IMU sample: the filter state predicted to that sample, with its
marginal covariances and the navigator's status. p_NB in m in N, q_BN [w, x, y, z] (world ->
body, Hamilton), v_N in m/s in N, biases in the body frame B (FRD).
)doc")
      .def_property_readonly(
          "t_ns", [](const NavOutput& o) { return o.estimate.t_ns; }, "Time of the IMU sample, ns.")
      .def_readonly("filter_t_ns", &NavOutput::filter_t_ns,
                    "Time of the filter state behind it (the delayed horizon), ns.")
      .def_property_readonly(
          "status", [](const NavOutput& o) { return std::string(ToString(o.status)); },
          "initialising | gps_aided | visual_inertial | dead_reckoning | diverged.")
      .def_property_readonly(
          "p_NB", [](const NavOutput& o) { return ToList(o.estimate.p_NB); },
          "Position of the body in N, m.")
      .def_property_readonly(
          "q_BN", [](const NavOutput& o) { return ToList(o.estimate.q_BN); },
          "Attitude, world -> body, [w, x, y, z].")
      .def_property_readonly(
          "v_N", [](const NavOutput& o) { return ToList(o.estimate.v_N); }, "Velocity in N, m/s.")
      .def_property_readonly(
          "beta_a", [](const NavOutput& o) { return ToList(o.estimate.beta_a); },
          "Accelerometer bias, m/s².")
      .def_property_readonly(
          "beta_w", [](const NavOutput& o) { return ToList(o.estimate.beta_w); },
          "Gyro bias, rad/s.")
      .def_property_readonly(
          "P_p", [](const NavOutput& o) { return ToList(Eigen::MatrixXd(o.estimate.P_p)); },
          "Position covariance in N, m² (3x3 rows).")
      .def_property_readonly(
          "P_theta", [](const NavOutput& o) { return ToList(Eigen::MatrixXd(o.estimate.P_theta)); },
          "Attitude-error covariance (left perturbation, body frame), rad² (3x3 rows).")
      .def_property_readonly(
          "P_v_N", [](const NavOutput& o) { return ToList(Eigen::MatrixXd(o.estimate.P_v_N)); },
          "Velocity covariance in N, (m/s)² (3x3 rows).")
      .def_property_readonly(
          "sigma_p_N", [](const NavOutput& o) { return SigmaList(o.estimate.P_p); },
          "√diag P_p, m.")
      .def_property_readonly(
          "sigma_theta_B", [](const NavOutput& o) { return SigmaList(o.estimate.P_theta); },
          "√diag P_theta, rad.")
      .def_property_readonly(
          "sigma_v_N", [](const NavOutput& o) { return SigmaList(o.estimate.P_v_N); },
          "√diag P_v_N, m/s.")
      .def("__repr__", [](const NavOutput& o) {
        return "<vigil.NavOutput t_ns " + std::to_string(o.estimate.t_ns) + " " +
               ToString(o.status) + ">";
      });

  py::class_<UpdateReport>(m, "UpdateReport",
                           "One measurement update the filter attempted (accepted or gated).")
      .def_readonly("t_ns", &UpdateReport::t_ns, "Measurement time, ns.")
      .def_property_readonly(
          "kind", [](const UpdateReport& u) { return std::string(ToString(u.kind)); },
          "gps_position | gps_velocity | camera | zupt | baro | airspeed | mag | "
          "mag_declination | map_position | sideslip.")
      .def_readonly("accepted", &UpdateReport::accepted, "False when gated or unusable.")
      .def_readonly("nis", &UpdateReport::nis, "Normalised innovation squared rᵀ S⁻¹ r.")
      .def_readonly("dof", &UpdateReport::dof, "Degrees of freedom of the innovation.")
      .def_readonly("gate", &UpdateReport::gate, "χ² threshold applied (inf: none).")
      .def_readonly("reason", &UpdateReport::reason, "Empty when accepted, else why not.")
      .def_property_readonly(
          "innovation", [](const UpdateReport& u) { return ToList(u.innovation); },
          "r = z - h(x̂) (its first few entries), in the measurement's units.")
      .def_property_readonly(
          "S", [](const UpdateReport& u) { return ToList(u.S); },
          "Innovation covariance (its leading block), rows.")
      .def("__repr__", [](const UpdateReport& u) {
        return "<vigil.UpdateReport " + std::string(ToString(u.kind)) + " t_ns " +
               std::to_string(u.t_ns) + (u.accepted ? " accepted" : " rejected") + ">";
      });

  py::class_<Refusal>(m, "Refusal",
                      "A measurement refused as input (non-finite, absurd, late, out of order).")
      .def_readonly("t_ns", &Refusal::t_ns, "The measurement's own time stamp, ns.")
      .def_property_readonly(
          "sensor", [](const Refusal& r) { return std::string(ToString(r.sensor)); },
          "imu | gps | camera | baro | airspeed | mag | map.")
      .def_property_readonly(
          "cause", [](const Refusal& r) { return std::string(ToString(r.cause)); },
          "invalid | out_of_order | too_late | ahead | imu_gap | not_initialised | "
          "no_calibration.")
      .def_readonly("reason", &Refusal::reason, "The details.")
      .def("__repr__", [](const Refusal& r) {
        return "<vigil.Refusal " + std::string(ToString(r.sensor)) + " " +
               std::string(ToString(r.cause)) + ": " + r.reason + ">";
      });

  py::class_<PyNavigator>(m, "Navigator", R"doc(
The streaming navigator: push measurements in arrival order, read the estimate. Built from a
Config's navigator and estimator sections (the filter's IMU noise is estimator.imu_noise, the
world's gravity estimator.g_N: [0, 0, 9.81] for NED, [0, 0, -9.81] for a z-up world). No camera
and no integrity gate here: every GPS fix goes to the filter's own χ² gate.

Frames and units: N is the local navigation frame (NED by default), B the IMU/body frame (FRD:
x forward, y right, z down); t_ns integer nanoseconds (increasing for the IMU; other sensors may
arrive up to navigator.delay_window_s late and are fused at their own time).

One output per IMU sample once initialised (from GPS + IMU in motion, or static alignment) is
buffered until drain(); beyond max_outputs the oldest are dropped (dropped_outputs counts them;
max_outputs=0 keeps only `latest`). Update reports, refusals and status changes are buffered too
(drain_updates, drain_refusals, drain_status_changes).

    nav = vigil.Navigator(vigil.Config())
    nav.expect_gps()
    for each sample: nav.push_imu(t_ns, w_B, a_B) / nav.push_gps(t_ns, p_N, sigma_p=2.0) ...
    nav.flush(); outputs = nav.drain()
)doc")
      .def(py::init([](const PyConfig* config, std::size_t max_outputs) {
             return std::make_unique<PyNavigator>(ConfigOrDefault(config), max_outputs);
           }),
           py::arg("config") = py::none(), py::arg("max_outputs") = 100000,
           "A navigator with config.navigator, config.estimator (defaults without a config).")
      .def(
          "push_imu",
          [](PyNavigator& n, TimeNs t_ns, const py::handle& w_B, const py::handle& a_B) {
            ImuSample s;
            s.t_ns = t_ns;
            s.w_B = ToVector3(w_B, "w_B");
            s.a_B = ToVector3(a_B, "a_B");
            n.nav().Push(s);
          },
          py::arg("t_ns"), py::arg("w_B"), py::arg("a_B"),
          "One IMU sample: measured angular rate w_B (rad/s) and specific force a_B (m/s²) in B.")
      .def(
          "push_gps",
          [](PyNavigator& n, TimeNs t_ns, const py::handle& p_N, const py::object& sigma_p,
             const py::object& v_N, const py::object& sigma_v, const py::object& R_p,
             const py::object& R_v) {
            GpsFix f;
            f.t_ns = t_ns;
            f.p_N = ToVector3(p_N, "p_N");
            if (!R_p.is_none()) {
              f.R_p = ToMatrix3(R_p, "R_p");
            } else if (!sigma_p.is_none()) {
              f.R_p = CovarianceFromSigma(sigma_p, "sigma_p");
            } else {
              throw InputError("push_gps: give the fix's accuracy, sigma_p (m) or R_p (m²)");
            }
            if (!v_N.is_none()) {
              f.v_N = ToVector3(v_N, "v_N");
              if (!R_v.is_none()) {
                f.R_v = ToMatrix3(R_v, "R_v");
              } else if (!sigma_v.is_none()) {
                f.R_v = CovarianceFromSigma(sigma_v, "sigma_v");
              } else {
                throw InputError("push_gps: a velocity needs its accuracy, sigma_v (m/s) or R_v");
              }
            }
            n.nav().Push(f);
          },
          py::arg("t_ns"), py::arg("p_N"), py::arg("sigma_p") = py::none(),
          py::arg("v_N") = py::none(), py::arg("sigma_v") = py::none(), py::arg("R_p") = py::none(),
          py::arg("R_v") = py::none(),
          R"doc(One GPS fix at its time of validity t_ns: antenna position p_N in N (m) with σ
sigma_p (m; one number or three) or covariance R_p (m², 3x3), optionally velocity v_N (m/s) with
sigma_v or R_v. Geodetic fixes must be converted to N by the caller.)doc")
      .def(
          "push_baro",
          [](PyNavigator& n, TimeNs t_ns, double h, const std::optional<double>& kpa) {
            BaroSample s;
            s.t_ns = t_ns;
            s.pressure_altitude_m = h;
            s.static_pressure_kpa = kpa;
            n.nav().Push(s);
          },
          py::arg("t_ns"), py::arg("pressure_altitude_m"),
          py::arg("static_pressure_kpa") = py::none(),
          "One barometer sample: pressure altitude (m, up; ICAO standard atmosphere).")
      .def(
          "push_airspeed",
          [](PyNavigator& n, TimeNs t_ns, double ias) {
            AirspeedSample s;
            s.t_ns = t_ns;
            s.indicated_mps = ias;
            n.nav().Push(s);
          },
          py::arg("t_ns"), py::arg("indicated_mps"), "One pitot sample: indicated airspeed, m/s.")
      .def(
          "push_mag",
          [](PyNavigator& n, TimeNs t_ns, const py::handle& m_B) {
            MagSample s;
            s.t_ns = t_ns;
            s.m_B = ToVector3(m_B, "m_B");
            n.nav().Push(s);
          },
          py::arg("t_ns"), py::arg("m_B"),
          "One magnetometer sample: the field in B, in the sensor's units.")
      .def(
          "flush", [](PyNavigator& n) { n.nav().Flush(); },
          "End of data: fuses everything buffered and emits the output at the newest IMU sample.")
      .def(
          "expect_gps", [](PyNavigator& n) { n.nav().ExpectGps(); },
          "GPS fixes will come: under navigator.init.mode auto, wait for the GPS + IMU start "
          "instead of a static alignment with a guessed heading. Call before the first push.")
      .def(
          "set_mag_axes_stated",
          [](PyNavigator& n, bool stated) { n.nav().SetMagAxesStated(stated); }, py::arg("stated"),
          "Whether the magnetometer's axes are known (default True); if not, the navigator finds "
          "them in flight before fusing it (navigator.mag_orientation).")
      .def(
          "drain", [](PyNavigator& n) { return n.sink().TakeOutputs(); },
          "The outputs buffered since the last drain (list of NavOutput, oldest first).")
      .def(
          "drain_updates", [](PyNavigator& n) { return BufferSink::Take(n.sink().updates_); },
          "The update reports since the last call (list of UpdateReport).")
      .def(
          "drain_refusals", [](PyNavigator& n) { return BufferSink::Take(n.sink().refusals_); },
          "The refused measurements since the last call (list of Refusal).")
      .def(
          "drain_status_changes",
          [](PyNavigator& n) {
            py::list out;
            for (const StatusChange& s : BufferSink::Take(n.sink().statuses_)) {
              py::dict d;
              d["status"] = std::string(ToString(s.status));
              d["t_ns"] = s.t_ns;
              d["cause"] = s.cause;
              out.append(d);
            }
            return out;
          },
          "Status changes since the last call: a list of {status, t_ns (filter time), cause}.")
      .def_property_readonly(
          "latest",
          [](const PyNavigator& n) -> py::object {
            if (!n.sink().latest_) return py::none();
            return py::cast(*n.sink().latest_);
          },
          "The newest output (None before initialisation), whether drained or not.")
      .def_property_readonly(
          "buffered", [](const PyNavigator& n) { return n.sink().outputs_.size(); },
          "Outputs waiting to be drained.")
      .def_property_readonly(
          "dropped_outputs", [](const PyNavigator& n) { return n.sink().dropped_; },
          "Outputs dropped because more than max_outputs were waiting.")
      .def_property_readonly(
          "status", [](const PyNavigator& n) { return std::string(ToString(n.nav().status())); },
          "initialising | gps_aided | visual_inertial | dead_reckoning | diverged.")
      .def_property_readonly(
          "init_source",
          [](const PyNavigator& n) { return std::string(ToString(n.nav().init_source())); },
          "How the filter started: none | gps | static | truth.")
      .def_property_readonly(
          "diverged_cause", [](const PyNavigator& n) { return n.nav().diverged_cause(); },
          "Why the status became diverged ('' otherwise).")
      .def_property_readonly(
          "diverged_at_ns", [](const PyNavigator& n) { return n.nav().diverged_at_ns(); },
          "When it diverged (filter time, ns; -1 if not).")
      .def_property_readonly(
          "start_ns", [](const PyNavigator& n) { return n.nav().start_ns(); },
          "Time of the first filter state (-1 before initialisation), ns.")
      .def_property_readonly(
          "stats", [](const PyNavigator& n) { return StatsDict(n.nav().stats()); },
          "Counters of what the navigator received and did (navigator.h NavigatorStats).");
}

}  // namespace vigil::python
