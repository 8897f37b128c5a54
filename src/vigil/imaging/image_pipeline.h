// The image pipeline: camera frames for the filter made from pixels. Images come one at a time
// from the renderer (from the dataset's true poses) or from an EuRoC cam0 folder, go through the
// KLT front end with a gyro rotation prior, and are discarded; only the tracked features are kept
// (Dataset.frames). Also the runs built on it: a simulated scenario flown on rendered images, and
// a dataset run on its recorded (or rendered) images. Front-end time is measured apart from the
// time spent making the images (rendering or decoding).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "vigil/eval/run_record.h"
#include "vigil/frontend/klt_tracker.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/run.h"
#include "vigil/sensors/types.h"
#include "vigil/vision_options/image_pipeline_options.h"

namespace vigil {

/// What the image pipeline did and what it cost.
struct ImagePipelineStats {
  std::string source;                       ///< render | folder
  std::size_t frames = 0;                   ///< images processed
  std::size_t frames_without_features = 0;  ///< e.g. textureless (black, saturated) images
  std::size_t observations = 0;             ///< features over all frames
  double image_s = 0.0;                     ///< total time making the images (render or read), s
  double image_ms_mean = 0.0;
  double frontend_s = 0.0;  ///< total KLT time, s
  double frontend_ms_mean = 0.0;
  double frontend_ms_p99 = 0.0;
  double pixel_sigma_px = 0.0;               ///< the σ given to the filter
  TrackStats tracks;                         ///< the front end's counters
  std::vector<std::uint64_t> track_lengths;  ///< histogram, alive tracks at their final length
};

/// The rotation R_B0B1 of the body from t0 to t1 integrated from the gyro:
/// R_NB1 = R_NB0 Π Exp(ω̄_k Δt_k) with ω̄_k the mean of the two samples bracketing each piece
/// of [t0, t1] (math.md (2.1) without bias correction: the raw rates). Identity when t1 <= t0;
/// the first / last sample's rate outside the IMU's span.
Eigen::Matrix3d GyroRotation(const std::vector<ImuSample>& imu, TimeNs t0_ns, TimeNs t1_ns);

/// The KLT prior of the camera rotation from frame C0 (at t0) to C1 (at t1):
/// R_C1C0 = R_CB R_B0B1ᵀ R_CBᵀ = R_CB Exp(-∫ω dt) R_CBᵀ.
Eigen::Matrix3d CameraRotationPrior(const std::vector<ImuSample>& imu, const Eigen::Matrix3d& R_CB,
                                    TimeNs t0_ns, TimeNs t1_ns);

/// Renders the camera images of data.truth at rate_hz with `camera` (options.render: world,
/// texture, sensor model), tracks them and replaces data.frames with the tracks; sets
/// data.camera = camera and data.pixel_sigma_px = options.pixel_sigma_px. Throws InputError
/// for bad options, a missing texture or a dataset without truth.
ImagePipelineStats RenderAndTrack(Dataset& data, const ImagePipelineOptions& options,
                                  const CameraOptions& camera, double rate_hz,
                                  const ProgressFn& progress = {});

/// Reads the images of the EuRoC camera folder cam_dir (its data.csv and data/) one at a time,
/// tracks them and replaces data.frames; the calibration is the folder's sensor.yaml, else
/// data.camera. Images outside the IMU's time span are skipped. Throws InputError naming the
/// file for a missing or unreadable image, an image whose size is not the calibration's, or
/// when there is no calibration.
ImagePipelineStats TrackImageFolder(Dataset& data, const ImagePipelineOptions& options,
                                    const std::string& cam_dir, const ProgressFn& progress = {});

/// options.source with "auto" resolved: "folder" when `dataset_dir` (empty: a simulated flight)
/// has camera images (mav0/cam0/data.csv, or options.folder) and the dataset has no frames of its
/// own (`dataset_has_frames`: e.g. cam0/features.csv), else "none". Other values unchanged.
ImageSource ResolveImageSource(const ImagePipelineOptions& options, const std::string& dataset_dir,
                               bool dataset_has_frames);

/// A run on frames made by the image pipeline.
struct ImageRun {
  RunRecord record;
  ImagePipelineStats images;
  /// Flight time / (front-end time + filter time): the pipeline's real-time factor without the
  /// rendering (or image decoding).
  double realtime_factor = 0.0;
};

/// config.sim simulated with `seed` without the landmark frames, then, for config.images.source
/// = render, rendered at sim.camera_sim.rate_hz with sim.camera_sim.camera, tracked and run
/// through the filter. source = none runs the simulated landmarks as RunScenario does; folder is
/// an InputError (a simulated flight has no recorded images).
/// `smoother`: the global back end behind the filter (RunFilter).
ImageRun RunScenarioWithImages(const Config& config, std::uint64_t seed,
                               const std::vector<PoseSample>& file_poses = {},
                               const ProgressFn& progress = {},
                               TrajectorySmoother* smoother = nullptr);

/// `data` read from dataset folder `dataset_dir` with its frames made by config.images: folder
/// (images.folder, or <dataset_dir>/mav0/cam0 when empty), render (from the dataset's truth with
/// sim.camera_sim's camera and rate), none (the dataset's own frames).
ImageRun RunDatasetWithImages(Dataset data, const Config& config, const std::string& dataset_dir,
                              const ProgressFn& progress = {},
                              TrajectorySmoother* smoother = nullptr);

}  // namespace vigil
