// The whole run configuration: simulator, estimator, run options and the image pipeline. One YAML
// file maps onto it (io/config_yaml.h loads it strictly); `vigil config --dump-defaults` prints
// it resolved.
#pragma once

#include <cstdint>
#include <string>

#include "vigil/core/enum_names.h"
#include "vigil/estimator/options.h"
#include "vigil/navigator/navigator.h"
#include "vigil/pipeline/integrity_options.h"
#include "vigil/pipeline/smoother.h"
#include "vigil/sensors/dataset_options.h"
#include "vigil/sim/simulator.h"
#include "vigil/vision_options/image_pipeline_options.h"
#include "vigil/vision_options/map_options.h"

namespace vigil {

/// Where a run's filter starts (RunOptions::init_source).
enum class RunInitSource { kSensors, kTruth };
constexpr std::array<EnumName<RunInitSource>, 2> EnumNames(RunInitSource) {
  return {{{RunInitSource::kSensors, "sensors"}, {RunInitSource::kTruth, "truth"}}};
}

struct RunOptions {
  std::uint64_t seed = 1;  ///< simulator seed (the CLI's --seed overrides it)
  double estimate_rate_hz =
      20.0;  ///< rate of the written estimate trajectory; 0 = every IMU sample
  /// Where the filter starts: "sensors" (GPS + IMU in motion or static alignment,
  /// navigator.init) or "truth" (the true state at the first IMU sample the truth covers: for
  /// evaluation studies only, never needed to navigate).
  RunInitSource init_source = RunInitSource::kSensors;
  bool init_biases_from_truth = false;  ///< init_source truth: start the biases at the truth
  /// init_source truth: draw the initial position, attitude and velocity error from P0 (seeded by
  /// `seed`) instead of starting exactly at the truth: what a Monte Carlo consistency check needs.
  bool perturb_initial_state = false;
  /// Stop the run this long after its start (the first IMU sample covered by the truth), s;
  /// 0 = run to the end of the IMU data.
  double duration_s = 0.0;
  /// Stop the run at the last camera frame when the data has frames: a real dataset's IMU often
  /// outlasts its images (EuRoC V1_01 micro: 4.7 s of images, 145 s of IMU), and the inertial
  /// flight after them is not what the estimate can support. false: fly on to the IMU's end.
  bool end_at_last_frame = true;
  /// GPS outages, "START_S:LENGTH_S[,START_S:LENGTH_S...]" in seconds from the first IMU sample:
  /// fixes inside are not fused but kept to measure the error against (eval/outage_metrics.h).
  std::string gps_outages;

  template <class V>
  void Visit(V& v) {
    v("seed", seed, "simulator seed");
    v("estimate_rate_hz", estimate_rate_hz, "output trajectory rate, Hz; 0 = every IMU sample");
    v("init_source", init_source,
      "sensors (GPS + IMU or static alignment) | truth (evaluation studies only)");
    v("init_biases_from_truth", init_biases_from_truth,
      "init_source truth: start bias estimates at the ground truth");
    v("perturb_initial_state", perturb_initial_state,
      "draw the initial p, θ, v error from P0 (Monte Carlo consistency runs)");
    v("duration_s", duration_s, "stop this long after the start, s; 0 = the whole IMU data");
    v("end_at_last_frame", end_at_last_frame,
      "stop at the last camera frame when the data has frames (false: to the IMU's end)");
    v("gps_outages", gps_outages,
      "GPS outages START_S:LENGTH_S[,...] from the first IMU sample: masked fixes are not fused, "
      "only compared with");
  }
  void Validate(const std::string& where) const;
};

struct Config {
  SimOptions sim;
  EstimatorOptions estimator;
  NavigatorOptions navigator;  ///< streaming front of the filter: delay window, init, divergence
  RunOptions run;
  IntegrityRunOptions integrity;  ///< GPS gatekeeper of the run (pipeline/integrity_gate.h)
  /// Camera frames from images (rendered or read) through the KLT front end; applied by the
  /// vision library (imaging/image_pipeline.h) before RunFilter, which never reads it.
  ImagePipelineOptions images;
  /// What a recorded dataset does not state (GPS accuracy, IMU noise); read by the dataset reader.
  DatasetOptions dataset;
  /// Map matching (issue 13): fixes from the images against a georeferenced map; applied by the
  /// vision library (map/rendered_map_fixes.h), which RunStream takes as a MapFixSource.
  MapOptions map;
  /// The global back end (issue 14, pipeline/smoother.h): a pose graph over the keyframes,
  /// applied by the back-end library (backend/backend.h), which RunStream takes as a
  /// TrajectorySmoother.
  BackendOptions backend;

  template <class V>
  void Visit(V& v) {
    v("sim", sim, "flight simulator");
    v("estimator", estimator, "navigation filter");
    v("navigator", navigator,
      "streaming navigator: late-measurement window, initialisation, divergence");
    v("run", run, "run and output options");
    v("integrity", integrity, "GPS integrity: spoofing monitor, baseline gate or none");
    v("images", images, "image pipeline: rendered or recorded images through the KLT front end");
    v("dataset", dataset, "recorded datasets: assumed GPS accuracy and IMU noise when not stated");
    v("map", map, "map matching: absolute position from the camera against a georeferenced map");
    v("backend", backend,
      "global back end: pose graph over the front end's keyframes, the written trajectory");
  }
  /// Validates every section; throws InputError naming the field ("estimator.initial.p_m").
  void Validate() const;
};

}  // namespace vigil
