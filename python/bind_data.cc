// vigil.Dataset: a flight's samples (sensors/types.h Dataset) as read from an EuRoC/ASL folder
// (io/euroc.h ReadAslDataset) or simulated (sim/simulator.h Simulate), shown to Python as
// columns: one dict per sensor of equally long lists, ready for numpy.asarray.
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include "bindings.h"
#include "vigil/core/error.h"
#include "vigil/core/time.h"
#include "vigil/io/euroc.h"
#include "vigil/io/geodetic_gps_csv.h"
#include "vigil/io/trajectory_io.h"
#include "vigil/sim/simulator.h"
#ifdef VIGIL_PYTHON_WITH_VISION
#include "vigil/map/terrain_grid.h"
#endif

namespace vigil::python {
namespace {

using DatasetPtr = std::shared_ptr<Dataset>;

py::dict ImuColumns(const Dataset& d) {
  py::list t, w, a;
  for (const ImuSample& s : d.imu) {
    t.append(s.t_ns);
    w.append(ToList(s.w_B));
    a.append(ToList(s.a_B));
  }
  py::dict out;
  out["t_ns"] = t;
  out["w_B"] = w;
  out["a_B"] = a;
  return out;
}

py::dict GpsColumns(const Dataset& d) {
  const Eigen::Vector3d nan3 = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  py::list t, p, sp, v, sv, attacked;
  for (std::size_t i = 0; i < d.gps.size(); ++i) {
    const GpsFix& f = d.gps[i];
    t.append(f.t_ns);
    p.append(ToList(f.p_N));
    sp.append(SigmaList(f.R_p));
    v.append(ToList(f.v_N ? *f.v_N : nan3));
    sv.append(f.v_N ? SigmaList(f.R_v) : ToList(nan3));
    attacked.append(i < d.gps_attacked.size() && d.gps_attacked[i]);
  }
  py::dict out;
  out["t_ns"] = t;
  out["p_N"] = p;
  out["sigma_p"] = sp;
  out["v_N"] = v;
  out["sigma_v"] = sv;
  out["attacked"] = attacked;
  return out;
}

py::dict TruthColumns(const std::vector<TruthSample>& truth) {
  py::list t, p, q, v, ba, bw;
  for (const TruthSample& s : truth) {
    t.append(s.t_ns);
    p.append(ToList(s.p_NB));
    q.append(ToList(s.q_BN));
    v.append(ToList(s.v_N));
    ba.append(ToList(s.beta_a));
    bw.append(ToList(s.beta_w));
  }
  py::dict out;
  out["t_ns"] = t;
  out["p_NB"] = p;
  out["q_BN"] = q;
  out["v_N"] = v;
  out["beta_a"] = ba;
  out["beta_w"] = bw;
  return out;
}

py::dict Counts(const Dataset& d) {
  py::dict out;
  out["imu"] = d.imu.size();
  out["gps"] = d.gps.size();
  out["truth"] = d.truth.size();
  out["baro"] = d.baro.size();
  out["airspeed"] = d.airspeed.size();
  out["mag"] = d.mag.size();
  out["frames"] = d.frames.size();
  out["onboard"] = d.onboard.size();
  return out;
}

/// The poses of the from_file scenario (empty for the others), as `vigil run` loads them.
std::vector<PoseSample> ScenarioPoses(const Config& config) {
  if (config.sim.scenario != "from_file") return {};
  if (config.sim.trajectory.file.empty()) {
    throw InputError(
        "sim.trajectory.file: the from_file scenario needs a trajectory file "
        "(TUM or EuRoC ground-truth CSV)");
  }
  return ReadPoseFile(config.sim.trajectory.file, config.sim.trajectory.file_format);
}

}  // namespace

DatasetPtr SimulateDataset(const Config& given, std::uint64_t seed) {
  Config config = given;
#ifdef VIGIL_PYTHON_WITH_VISION
  // sim.terrain.dem (map/terrain_grid.h); without it the simulator refuses.
  LoadTerrain(config, VIGIL_SOURCE_DIR);
#endif
  const std::vector<PoseSample> poses = ScenarioPoses(config);
  std::optional<GeodeticGpsLog> gps;
  if (!config.sim.gps.file.empty()) gps = ReadSimGpsFile(config.sim.gps);
  return std::make_shared<Dataset>(Simulate(config.sim, seed, poses, gps ? &*gps : nullptr));
}

std::vector<PoseSample> LoadScenarioPoses(const Config& config) { return ScenarioPoses(config); }

void BindData(py::module_& m) {
  py::class_<Dataset, DatasetPtr>(m, "Dataset", R"doc(
A flight's samples, time-ordered: IMU (body frame B, FRD), GPS fixes (antenna position in N with
σ), ground truth (may be empty), barometer, airspeed, magnetometer and camera frames. N is NED
for simulated flights and geodetic logs, z-up for EuRoC data (see g_N). Each sensor's samples are
a dict of equally long lists (a new one at each access: keep it in a variable).
Made by read_dataset() or simulate(); run it with run(dataset, config).
)doc")
      .def_readonly("name", &Dataset::name, "The dataset's name (vigil.yaml, or the folder's).")
      .def_property_readonly(
          "g_N", [](const Dataset& d) { return ToList(d.g_N); },
          "Gravity in N, m/s² ([0, 0, 9.81] in a NED world, [0, 0, -9.81] in EuRoC's z-up one).")
      .def_readonly("gps_latency_s", &Dataset::gps_latency_s,
                    "Each fix reaches the navigator this long after its time of validity, s.")
      .def_property_readonly("counts", &Counts,
                             "Samples per sensor: {imu, gps, truth, baro, airspeed, mag, frames, "
                             "onboard}.")
      .def_property_readonly(
          "duration_s",
          [](const Dataset& d) {
            return d.imu.size() < 2 ? 0.0 : ToSeconds(d.imu.back().t_ns - d.imu.front().t_ns);
          },
          "Span of the IMU data, s.")
      .def_property_readonly(
          "imu", &ImuColumns,
          "{t_ns, w_B (measured angular rate, rad/s), a_B (measured specific force, m/s²)}.")
      .def_property_readonly(
          "gps", &GpsColumns,
          "{t_ns (time of validity), p_N (m), sigma_p (√diag R_p, m), v_N (m/s; NaN without "
          "velocity), sigma_v (m/s), attacked (simulated attack label; False for real data)}.")
      .def_property_readonly(
          "truth", [](const Dataset& d) { return TruthColumns(d.truth); },
          "{t_ns, p_NB (m), q_BN ([w, x, y, z], world -> body), v_N (m/s), beta_a (m/s²), "
          "beta_w (rad/s)}; empty lists without ground truth.")
      .def_property_readonly(
          "onboard", [](const Dataset& d) { return TruthColumns(d.onboard); },
          "A navigation solution recorded with the data (e.g. the aircraft's EKF), in N, as "
          "truth's columns: for comparison only, not ground truth.")
      .def_property_readonly(
          "baro",
          [](const Dataset& d) {
            py::list t, h;
            for (const BaroSample& s : d.baro) {
              t.append(s.t_ns);
              h.append(s.pressure_altitude_m);
            }
            py::dict out;
            out["t_ns"] = t;
            out["pressure_altitude_m"] = h;
            return out;
          },
          "{t_ns, pressure_altitude_m (m, up, ICAO standard atmosphere)}.")
      .def_property_readonly(
          "airspeed",
          [](const Dataset& d) {
            py::list t, v;
            for (const AirspeedSample& s : d.airspeed) {
              t.append(s.t_ns);
              v.append(s.indicated_mps);
            }
            py::dict out;
            out["t_ns"] = t;
            out["indicated_mps"] = v;
            return out;
          },
          "{t_ns, indicated_mps (indicated airspeed, m/s)}.")
      .def_property_readonly(
          "mag",
          [](const Dataset& d) {
            py::list t, b;
            for (const MagSample& s : d.mag) {
              t.append(s.t_ns);
              b.append(ToList(s.m_B));
            }
            py::dict out;
            out["t_ns"] = t;
            out["m_B"] = b;
            return out;
          },
          "{t_ns, m_B (field in B, the sensor's units, uncalibrated)}.")
      .def_property_readonly(
          "frames",
          [](const Dataset& d) {
            py::list t, n;
            for (const CameraFrame& f : d.frames) {
              t.append(f.t_ns);
              n.append(f.features.size());
            }
            py::dict out;
            out["t_ns"] = t;
            out["features"] = n;
            return out;
          },
          "{t_ns, features (tracked features in the frame)}: the camera frames the data holds "
          "(a recorded image folder gets its frames from the image pipeline in run_dataset).")
      .def_property_readonly(
          "has_camera", [](const Dataset& d) { return d.camera.has_value(); },
          "Whether the data has a camera calibration.")
      .def_property_readonly(
          "imu_noise",
          [](const Dataset& d) -> py::object {
            if (!d.imu_noise) return py::none();
            py::dict out;
            out["accel_noise_density"] = d.imu_noise->accel_noise_density;
            out["gyro_noise_density"] = d.imu_noise->gyro_noise_density;
            out["accel_random_walk"] = d.imu_noise->accel_random_walk;
            out["gyro_random_walk"] = d.imu_noise->gyro_random_walk;
            return out;
          },
          "The IMU noise densities the data states (m/s²/√Hz, rad/s/√Hz, m/s³/√Hz, rad/s²/√Hz), "
          "or None.")
      .def_property_readonly(
          "geo_origin",
          [](const Dataset& d) -> py::object {
            if (!d.geo_origin) return py::none();
            py::list out;
            out.append(d.geo_origin->lat_deg);
            out.append(d.geo_origin->lon_deg);
            out.append(d.geo_origin->h_m);
            return out;
          },
          "Geodetic origin of N [lat deg, lon deg, WGS-84 height m] when N is a local NED frame, "
          "else None.")
      .def_readonly("notes", &Dataset::notes, "What the reader left out and why.")
      .def_readonly("warnings", &Dataset::warnings,
                    "What the producer of the data found questionable but not fatal.")
      .def(
          "write", [](const Dataset& d, const std::string& dir) { WriteAslDataset(d, dir); },
          py::arg("dir"),
          "Writes the dataset as an EuRoC/ASL folder dir/mav0/... (read back by read_dataset; "
          "what `vigil simulate` writes).")
      .def("__repr__", [](const Dataset& d) {
        return "<vigil.Dataset '" + d.name + "' " + py::repr(Counts(d)).cast<std::string>() + ">";
      });

  m.def(
      "read_dataset",
      [](const std::string& dir, const PyConfig* config) {
        const Config c = ConfigOrDefault(config);
        py::gil_scoped_release release;
        return std::make_shared<Dataset>(ReadAslDataset(dir, c.dataset));
      },
      py::arg("dir"), py::arg("config") = py::none(),
      R"doc(Reads an EuRoC/ASL dataset folder (the folder holding mav0/, or mav0/ itself), as
`vigil run --dataset` does; `config.dataset` supplies what a recorded log does not state (GPS
accuracy, IMU noise). Raises InputError naming file:line for a missing or malformed file.)doc");
  m.def(
      "simulate",
      [](const PyConfig* config, const std::optional<std::uint64_t>& seed) {
        const Config c = ConfigOrDefault(config);
        const std::uint64_t s = seed ? *seed : c.run.seed;
        py::gil_scoped_release release;
        return SimulateDataset(c, s);
      },
      py::arg("config") = py::none(), py::arg("seed") = py::none(),
      R"doc(Simulates config.sim (the whole flight, in memory: run.duration_s applies to runs, not
here) with `seed` (default run.seed):
truth, IMU, GPS, air data and landmark camera frames, as `vigil simulate` writes them. The same
seed gives the same samples, bit for bit.)doc");
}

}  // namespace vigil::python
