// Runs and their results: a simulated scenario streamed through the Navigator (pipeline/
// stream_run.h RunStream over sim/simulator.h SimulationStream, as `vigil run --scenario`), a
// dataset folder (io/euroc.h, pipeline/run.h RunFilter, as `vigil run --dataset`), an in-memory
// Dataset, `vigil eval` on two files and a run folder read back (io/run_io.h). Every run returns a
// vigil.RunResult: the metrics as the dict of metrics.json, and the trajectory as columns.
// Runs release the GIL; Ctrl-C stops them (PythonProgress).
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bindings.h"
#include "vigil/backend/backend.h"
#include "vigil/core/error.h"
#include "vigil/eval/metrics.h"
#include "vigil/io/config_yaml.h"
#include "vigil/io/euroc.h"
#include "vigil/io/geodetic_gps_csv.h"
#include "vigil/io/run_extras_json.h"
#include "vigil/io/run_io.h"
#include "vigil/pipeline/stream_run.h"
#include "vigil/runtime/async_smoother.h"
#include "vigil/sim/simulator.h"
#ifdef VIGIL_PYTHON_WITH_VISION
#include "vigil/imaging/image_pipeline.h"
#include "vigil/map/rendered_map_fixes.h"
#include "vigil/map/terrain_grid.h"
#include "vigil/render/ground_texture.h"
#endif

namespace vigil::python {
namespace {

/// What a run gives back to Python (a RunRecord's parts, or a streamed run's).
struct PyRunResult {
  std::string name;
  std::uint64_t seed = 0;
  Eigen::Vector3d g_N = Eigen::Vector3d(0.0, 0.0, 9.81);
  Metrics metrics;
  nlohmann::json extras = nlohmann::json::object();  ///< metrics.json's keys besides Metrics
  std::vector<EstimateSample> estimate;
  /// The written trajectory (trajectory.tum): the back end's when the run had one.
  std::vector<PoseSample> written;
  std::vector<ErrorSample> errors;
  std::vector<TruthSample> truth;  ///< at the errors' times
  std::vector<UpdateReport> updates;
  std::vector<std::string> warnings;
  std::vector<std::string> notes;
  std::string resolved_config_yaml;
};

/// Keeps a streamed run's outputs (or nothing, when the caller wants only the metrics: then the
/// run holds constant memory whatever the flight's length).
class CollectSink : public RunSink {
 public:
  CollectSink(PyRunResult& out, bool keep) : out_(out), keep_(keep) {}
  void OnEstimate(const EstimateSample& e) override {
    if (keep_) out_.estimate.push_back(e);
  }
  void OnUpdate(const UpdateReport& r) override {
    if (keep_) out_.updates.push_back(r);
  }
  void OnWritten(const PoseSample& p) override {
    if (keep_) out_.written.push_back(p);
  }
  void OnError(const TruthSample& truth, const ErrorSample& error) override {
    if (!keep_) return;
    out_.truth.push_back(truth);
    out_.errors.push_back(error);
  }

 private:
  PyRunResult& out_;
  bool keep_;
};

/// Reports the gate decided itself, merged by time into the filter's (as updates.csv has them).
void MergeUpdates(std::vector<UpdateReport>& updates, const std::vector<UpdateReport>& more) {
  const std::size_t n = updates.size();
  updates.insert(updates.end(), more.begin(), more.end());
  std::inplace_merge(updates.begin(), updates.begin() + static_cast<std::ptrdiff_t>(n),
                     updates.end(),
                     [](const UpdateReport& a, const UpdateReport& b) { return a.t_ns < b.t_ns; });
}

PyRunResult FromRecord(RunRecord&& rec, bool keep) {
  PyRunResult out;
  out.name = rec.label.empty() ? rec.scenario : rec.label;
  out.seed = rec.seed;
  out.g_N = rec.g_N;
  out.metrics = rec.metrics;
  AddRunExtrasToJson(rec, out.extras);
  out.warnings = rec.warnings;
  out.resolved_config_yaml = rec.resolved_config_yaml;
  if (keep) {
    // An in-memory run has no back end: its written trajectory is the estimate's poses.
    for (const EstimateSample& e : rec.estimate) out.written.push_back({e.t_ns, e.p_NB, e.q_BN});
    out.estimate = std::move(rec.estimate);
    out.updates = std::move(rec.updates);
    out.errors = std::move(rec.errors);
    // The truth at each error sample, as a streamed run gives it (the record's is at IMU rate).
    if (!rec.truth.empty()) {
      for (const ErrorSample& e : out.errors)
        out.truth.push_back(InterpolateTruth(rec.truth, e.t_ns));
    }
  }
  return out;
}

#ifdef VIGIL_PYTHON_WITH_VISION

PyRunResult FromImageRun(ImageRun&& run, bool keep) {
  const ImagePipelineStats images = run.images;
  const double realtime = run.realtime_factor;
  PyRunResult out = FromRecord(std::move(run.record), keep);
  nlohmann::json j;
  j["source"] = images.source;
  j["frames"] = images.frames;
  j["frames_without_features"] = images.frames_without_features;
  j["observations"] = images.observations;
  j["frontend_ms_mean"] = images.frontend_ms_mean;
  j["frontend_ms_p99"] = images.frontend_ms_p99;
  j["pixel_sigma_px"] = images.pixel_sigma_px;
  j["realtime_factor"] = std::isfinite(realtime) ? nlohmann::json(realtime) : nlohmann::json();
  out.extras["images"] = j;
  return out;
}
#endif

/// images.source render/folder and map.enabled need the vision library.
void RequireVisionFor(const Config& c, bool dataset) {
#ifdef VIGIL_PYTHON_WITH_VISION
  (void)c, (void)dataset;
#else
  if (c.images.source == ImageSource::kRender || c.images.source == ImageSource::kFolder) {
    throw InputError("images.source " + std::string(ToString(c.images.source)) +
                     ": this vigil module was built without the vision library "
                     "(VIGIL_WITH_VISION off)");
  }
  if (c.map.enabled && !dataset) {
    throw InputError("map.enabled: this vigil module was built without the vision library");
  }
#endif
}

PyRunResult RunScenarioImpl(Config c, bool keep, const ProgressFn& progress) {
  RequireVisionFor(c, false);
#ifdef VIGIL_PYTHON_WITH_VISION
  // A relative texture folder from the source tree too, as `vigil run` (render/ground_texture.h).
  c.images.render.texture.texture_dir =
      FindTextureDir(c.images.render.texture.texture_dir, VIGIL_SOURCE_DIR);
  LoadTerrain(c, VIGIL_SOURCE_DIR);  // sim.terrain.dem (map/terrain_grid.h)
#endif
  const std::vector<PoseSample> poses = LoadScenarioPoses(c);
#ifdef VIGIL_PYTHON_WITH_VISION
  if (ResolveImageSource(c.images, "", false) != ImageSource::kNone) {
    // Rendered images run in memory through the front end, as in `vigil run`.
    PyRunResult out = FromImageRun(RunScenarioWithImages(c, c.run.seed, poses, progress), keep);
    out.resolved_config_yaml = DumpConfig(c);
    return out;
  }
#endif
  std::optional<GeodeticGpsLog> recorded_gps;
  if (!c.sim.gps.file.empty()) recorded_gps = ReadSimGpsFile(c.sim.gps);
  SimulationStream stream(c.sim, c.run.seed, poses, recorded_gps ? &*recorded_gps : nullptr);
  PyRunResult out;
  CollectSink sink(out, keep);
  MapFixSource* map_source = nullptr;
#ifdef VIGIL_PYTHON_WITH_VISION
  std::optional<RenderedMapFixes> map_fixes;
  if (c.map.enabled) map_source = &map_fixes.emplace(c);
#endif
  // The global back end as in `vigil run` (on its own thread when there is a second core for
  // it): its figures in the metrics, its trajectory in `written`.
  std::unique_ptr<TrajectorySmoother> backend;
  if (c.backend.mode != BackendMode::kOff)
    backend = MakeBackend(c.backend, std::thread::hardware_concurrency() >= 2);
  StreamRunResult r = RunStream(stream, c, sink, progress, nullptr, map_source, backend.get());
  out.name = r.name;
  out.seed = c.run.seed;
  out.g_N = r.g_N;
  out.metrics = r.metrics;
  RunRecord extras;  // the figures WriteRunFolder adds to metrics.json
  extras.outage = r.outage;
  extras.aux_final = r.aux_final;
  extras.mag_axes = r.mag_axes;
  extras.mag_axes_decided_s = r.mag_axes_decided_s;
  AddRunExtrasToJson(extras, out.extras);
#ifdef VIGIL_PYTHON_WITH_VISION
  if (map_fixes) out.extras["map"] = ToJson(map_fixes->stats());
#endif
  if (keep) MergeUpdates(out.updates, r.gate_updates);
  out.warnings = stream.info().warnings;
  out.resolved_config_yaml = DumpConfig(c);
  return out;
}

PyRunResult RunDatasetImpl(const std::string& dir, const Config& c, bool keep,
                           const ProgressFn& progress) {
  RequireVisionFor(c, true);
  if (c.map.enabled) {
    throw InputError(
        "map.enabled: map matching runs on simulated flights with the landmark camera "
        "(images.source none) for now; recorded images are not matched yet");
  }
  Dataset data = ReadAslDataset(dir, c.dataset);
  const std::vector<std::string> notes = data.notes;
  PyRunResult out;
#ifdef VIGIL_PYTHON_WITH_VISION
  if (ResolveImageSource(c.images, dir, !data.frames.empty()) != ImageSource::kNone) {
    out = FromImageRun(RunDatasetWithImages(std::move(data), c, dir, progress), keep);
  } else {
    out = FromRecord(RunFilter(data, c, progress), keep);
  }
#else
  out = FromRecord(RunFilter(data, c, progress), keep);
#endif
  out.seed = 0;  // recorded data has no seed
  out.notes = notes;
  out.resolved_config_yaml = DumpConfig(c);
  return out;
}

py::dict EstimateColumns(const std::vector<EstimateSample>& est) {
  py::list t, p, q, v, ba, bw, sp, st, sv, sba, sbw;
  for (const EstimateSample& e : est) {
    t.append(e.t_ns);
    p.append(ToList(e.p_NB));
    q.append(ToList(e.q_BN));
    v.append(ToList(e.v_N));
    ba.append(ToList(e.beta_a));
    bw.append(ToList(e.beta_w));
    sp.append(SigmaList(e.P_p));
    st.append(SigmaList(e.P_theta));
    sv.append(SigmaList(e.P_v_N));
    sba.append(ToList(e.sigma_beta_a));
    sbw.append(ToList(e.sigma_beta_w));
  }
  py::dict out;
  out["t_ns"] = t;
  out["p_NB"] = p;
  out["q_BN"] = q;
  out["v_N"] = v;
  out["beta_a"] = ba;
  out["beta_w"] = bw;
  out["sigma_p_N"] = sp;
  out["sigma_theta_B"] = st;
  out["sigma_v_N"] = sv;
  out["sigma_beta_a"] = sba;
  out["sigma_beta_w"] = sbw;
  return out;
}

py::dict PoseColumns(const std::vector<PoseSample>& poses) {
  py::list t, p, q;
  for (const PoseSample& s : poses) {
    t.append(s.t_ns);
    p.append(ToList(s.p_NB));
    q.append(ToList(s.q_BN));
  }
  py::dict out;
  out["t_ns"] = t;
  out["p_NB"] = p;
  out["q_BN"] = q;
  return out;
}

py::dict ErrorColumns(const std::vector<ErrorSample>& errors) {
  py::list t, d, e2d, drift, ep, ev, et, sp, sv, st, np, na;
  for (const ErrorSample& e : errors) {
    t.append(e.t_ns);
    d.append(e.d_m);
    e2d.append(e.e2d_m);
    drift.append(e.drift_pct);
    ep.append(ToList(e.err_p_N));
    ev.append(ToList(e.err_v_N));
    et.append(ToList(e.err_theta_B));
    sp.append(ToList(e.sigma_p_N));
    sv.append(ToList(e.sigma_v_N));
    st.append(ToList(e.sigma_theta_B));
    np.append(e.nees_pos);
    na.append(e.nees_att);
  }
  py::dict out;
  out["t_ns"] = t;
  out["d_m"] = d;
  out["e2d_m"] = e2d;
  out["drift_pct"] = drift;
  out["err_p_N"] = ep;
  out["err_v_N"] = ev;
  out["err_theta_B"] = et;
  out["sigma_p_N"] = sp;
  out["sigma_v_N"] = sv;
  out["sigma_theta_B"] = st;
  out["nees_pos"] = np;
  out["nees_att"] = na;
  return out;
}

py::dict TruthColumns(const std::vector<TruthSample>& truth) {
  py::list t, p, q, v;
  for (const TruthSample& s : truth) {
    t.append(s.t_ns);
    p.append(ToList(s.p_NB));
    q.append(ToList(s.q_BN));
    v.append(ToList(s.v_N));
  }
  py::dict out;
  out["t_ns"] = t;
  out["p_NB"] = p;
  out["q_BN"] = q;
  out["v_N"] = v;
  return out;
}

py::dict UpdateColumns(const std::vector<UpdateReport>& updates) {
  py::list t, kind, accepted, nis, dof, gate, reason;
  for (const UpdateReport& u : updates) {
    t.append(u.t_ns);
    kind.append(ToString(u.kind));
    accepted.append(u.accepted);
    nis.append(u.nis);
    dof.append(u.dof);
    gate.append(u.gate);
    reason.append(u.reason);
  }
  py::dict out;
  out["t_ns"] = t;
  out["kind"] = kind;
  out["accepted"] = accepted;
  out["nis"] = nis;
  out["dof"] = dof;
  out["gate"] = gate;
  out["reason"] = reason;
  return out;
}

/// Runs `body` with the GIL released and a progress callback that lets Ctrl-C stop it.
template <class F>
PyRunResult Released(const py::object& progress, F body) {
  const ProgressFn fn = PythonProgress(progress);
  py::gil_scoped_release release;
  return body(fn);
}

}  // namespace

void BindRun(py::module_& m) {
  py::class_<PyRunResult>(m, "RunResult", R"doc(
What a run gives back: `metrics`, the dict metrics.json holds (NaN where it writes null), and,
unless the run was made with keep_trajectory=False, the estimate, the errors against the truth,
the truth at those times and every update report, each as a dict of equally long lists (a new
one at each access: keep it in a variable). N is the data's navigation frame (g_N), B the body
frame (FRD); t_ns in ns.
)doc")
      .def_readonly("name", &PyRunResult::name, "The scenario (or preset) or dataset name.")
      .def_readonly("seed", &PyRunResult::seed, "Simulator seed (0 for recorded data).")
      .def_property_readonly(
          "g_N", [](const PyRunResult& r) { return ToList(r.g_N); }, "Gravity in N, m/s².")
      .def_property_readonly(
          "metrics", [](const PyRunResult& r) { return JsonToPython(MetricsToJson(r.metrics)); },
          R"doc(The headline figures (scenarios.md §3), keyed as in metrics.json: flight_s,
distance_m, drift_pct_final (100 e2d / distance, %), e2d_final_m, e2d_max_m, ate_m, nees_pos_mean,
gps_fixes_accepted, status_final ("ok" | "diverged" | "initialising"), init_source, wall_s,
realtime_factor, ... NaN where a figure does not apply. A run that diverged or never initialised
returns normally: status_final says so.)doc")
      .def_property_readonly(
          "extras", [](const PyRunResult& r) { return JsonToPython(r.extras); },
          "The other keys of metrics.json: GPS outage figures (run.gps_outages), onboard "
          "comparison, geodetic origin, auxiliary states, and 'images' / 'map' for runs with "
          "images or map matching.")
      .def_property_readonly(
          "estimate", [](const PyRunResult& r) { return EstimateColumns(r.estimate); },
          "The estimate at run.estimate_rate_hz: {t_ns, p_NB (m), q_BN ([w, x, y, z], world -> "
          "body), v_N (m/s), beta_a (m/s²), beta_w (rad/s), sigma_p_N (m), sigma_theta_B (rad, "
          "left body-frame error), sigma_v_N (m/s), sigma_beta_a, sigma_beta_w}.")
      .def_property_readonly(
          "written", [](const PyRunResult& r) { return PoseColumns(r.written); },
          "The written trajectory (vigil run's trajectory.tum): the global back end's smoothed "
          "poses when the run had one (metrics['backend'] == 'pose_graph'), else the estimate's "
          "(recorded datasets and image runs, which run in memory without it): {t_ns, p_NB (m), "
          "q_BN ([w, x, y, z])}.")
      .def_property_readonly(
          "errors", [](const PyRunResult& r) { return ErrorColumns(r.errors); },
          "Errors against the truth at the estimates inside it (eval/metrics.h ComputeErrors): "
          "{t_ns, d_m (horizontal distance flown), e2d_m (horizontal error), drift_pct, err_p_N "
          "(estimate - truth, m), err_v_N, err_theta_B (rad), sigma_p_N, sigma_v_N, "
          "sigma_theta_B, nees_pos, nees_att}.")
      .def_property_readonly(
          "truth", [](const PyRunResult& r) { return TruthColumns(r.truth); },
          "The truth at the times of `errors`: {t_ns, p_NB, q_BN, v_N}.")
      .def_property_readonly(
          "updates", [](const PyRunResult& r) { return UpdateColumns(r.updates); },
          "Every measurement update: {t_ns, kind (gps_position, camera, baro, ...), accepted, "
          "nis, dof, gate (χ² threshold, inf: none), reason (why not accepted)}.")
      .def_readonly("warnings", &PyRunResult::warnings,
                    "The data's warnings (what `vigil run` prints as warnings).")
      .def_readonly("notes", &PyRunResult::notes, "What the dataset reader left out and why.")
      .def_readonly("resolved_config", &PyRunResult::resolved_config_yaml,
                    "The configuration the run used, as YAML (resolved_config.yaml).")
      .def("__repr__", [](const PyRunResult& r) {
        const auto fmt = [](double x) {
          return std::isfinite(x) ? py::repr(py::float_(x)).cast<std::string>()
                                  : std::string("nan");
        };
        return "<vigil.RunResult '" + r.name + "' seed " + std::to_string(r.seed) + ": " +
               fmt(r.metrics.flight_s) + " s, drift " + fmt(r.metrics.drift_pct_final) +
               " %, e2d " + fmt(r.metrics.e2d_final_m) + " m, " + r.metrics.status_final + ">";
      });

  m.def(
      "run_scenario",
      [](const PyConfig* config, const std::optional<std::uint64_t>& seed, bool keep_trajectory,
         const py::object& progress) {
        Config c = ConfigOrDefault(config);
        if (seed) c.run.seed = *seed;
        PyRunResult out = Released(progress, [&](const ProgressFn& fn) {
          return RunScenarioImpl(std::move(c), keep_trajectory, fn);
        });
        if (config && !config->preset().empty()) out.name = config->preset();
        return out;
      },
      py::arg("config") = py::none(), py::arg("seed") = py::none(),
      py::arg("keep_trajectory") = true, py::arg("progress") = py::none(),
      R"doc(Simulates config.sim with `seed` (default: run.seed) and runs the navigation filter on
it, streaming, as `vigil run --scenario` does (Config.for_scenario builds the config of a name or
preset): the filter starts from the sensors (or the truth, run.init_source), stops after
run.duration_s, fuses GPS through the configured integrity gate. With images.source render (or a
map-matching config) the frames are rendered and tracked first. Same config and seed: the same
result, bit for bit (except the wall-clock figures). keep_trajectory=False keeps only the metrics
(constant memory). progress(fraction) is called a few hundred times; Ctrl-C stops the run.)doc");

  m.def(
      "run_dataset",
      [](const std::string& dir, const PyConfig* config, bool keep_trajectory,
         const py::object& progress) {
        const Config c = ConfigOrDefault(config);
        return Released(progress, [&](const ProgressFn& fn) {
          return RunDatasetImpl(dir, c, keep_trajectory, fn);
        });
      },
      py::arg("dir"), py::arg("config") = py::none(), py::arg("keep_trajectory") = true,
      py::arg("progress") = py::none(),
      R"doc(Reads an EuRoC/ASL dataset folder and runs the filter on it, as `vigil run --dataset`
does: camera images (mav0/cam0/data.csv without features of its own) go through the image
pipeline first under images.source auto; the estimate of a dataset with a truth is scored in the
truth's gauge (metrics eval_alignment). Raises InputError for a missing or malformed dataset.)doc");

  m.def(
      "run",
      [](const std::shared_ptr<Dataset>& data, const PyConfig* config, bool keep_trajectory,
         const py::object& progress) {
        const Config c = ConfigOrDefault(config);
        return Released(progress, [&](const ProgressFn& fn) {
          PyRunResult out = FromRecord(RunFilter(*data, c, fn), keep_trajectory);
          out.notes = data->notes;
          out.resolved_config_yaml = DumpConfig(c);
          return out;
        });
      },
      py::arg("dataset"), py::arg("config") = py::none(), py::arg("keep_trajectory") = true,
      py::arg("progress") = py::none(),
      R"doc(Runs the filter on a Dataset in memory (read_dataset, simulate) with its own frames
(no image pipeline), as pipeline/run.h RunFilter. The result has the dataset's seed-free name.)doc");

  m.def(
      "evaluate",
      [](const std::string& groundtruth, const std::string& estimate, double gps_loss_s,
         bool z_up) {
        py::gil_scoped_release release;
        RunRecord rec;
        rec.label = estimate;
        rec.truth = ReadTruthFile(groundtruth);
        rec.estimate = ReadEstimateFile(estimate);
        rec.g_N = Eigen::Vector3d(0.0, 0.0, z_up ? -9.81 : 9.81);
        rec.errors = ComputeErrors(rec.truth, rec.estimate, rec.g_N);
        rec.metrics = ComputeMetrics(rec.truth, rec.estimate, {}, rec.g_N, gps_loss_s);
        return FromRecord(std::move(rec), true);
      },
      py::arg("groundtruth"), py::arg("estimate"),
      py::arg("gps_loss_s") = std::numeric_limits<double>::quiet_NaN(), py::arg("z_up") = false,
      R"doc(`vigil eval`: the metrics of an estimate file (estimate.csv or TUM) against a
ground-truth file (truth.csv, EuRoC ground-truth CSV or TUM). gps_loss_s: time of GPS loss in s
from the truth's start (for drift_pct_from_gps_loss); z_up: the world's z axis points up (EuRoC),
else NED. Sets 'horizontal'.)doc");

  m.def(
      "read_run_folder",
      [](const std::string& dir, const std::optional<std::size_t>& max_rows) {
        py::gil_scoped_release release;
        RunRecord rec = max_rows ? ReadRunFolderDecimated(dir, *max_rows) : ReadRunFolder(dir);
        return FromRecord(std::move(rec), true);
      },
      py::arg("dir"), py::arg("max_rows") = py::none(),
      R"doc(Reads the folder a `vigil run --out DIR` wrote (estimate.csv, metrics.json,
resolved_config.yaml; truth.csv, errors.csv, updates.csv when present). max_rows thins each file to
about that many rows, reading line by line (a long run in bounded memory).)doc");
}

}  // namespace vigil::python
