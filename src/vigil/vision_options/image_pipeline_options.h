// Options of the image pipeline (imaging/image_pipeline.h): where the camera images come from
// (rendered from the truth, or an EuRoC cam0 folder), the renderer and KLT front-end options, the
// gyro rotation prior and the pixel noise the filter assumes for the tracks. OpenCV-free, so
// that the run configuration (pipeline/config.h) holds it as its `images` section.
#pragma once

#include <string>

#include "vigil/core/enum_names.h"
#include "vigil/vision_options/frontend_options.h"
#include "vigil/vision_options/render_options.h"

namespace vigil {

/// Where a run's camera images come from (ImagePipelineOptions::source).
enum class ImageSource { kAuto, kNone, kRender, kFolder };
constexpr std::array<EnumName<ImageSource>, 4> EnumNames(ImageSource) {
  return {{{ImageSource::kAuto, "auto"},
           {ImageSource::kNone, "none"},
           {ImageSource::kRender, "render"},
           {ImageSource::kFolder, "folder"}}};
}

/// The renderer defaults of the image pipeline: RenderOptions with footprint_scale = 2.
inline RenderOptions AntiAliasedRenderOptions() {
  RenderOptions r;
  r.footprint_scale = 2.0;
  return r;
}

struct ImagePipelineOptions {
  /// auto (the default): folder for a dataset folder that has camera images (mav0/cam0/data.csv)
  /// and no tracked features of its own, else none (ResolveImageSource, imaging/image_pipeline.h);
  /// none: the dataset's own frames (simulated landmarks or features.csv) are used as they are;
  /// render: images rendered from the dataset's truth at sim.camera_sim.rate_hz with the
  /// sim.camera_sim.camera model (the simulated landmark frames are switched off);
  /// folder: images read from an EuRoC cam0 folder with its own sensor.yaml.
  ImageSource source = ImageSource::kAuto;
  std::string folder;  ///< source = folder: the cam0 folder; empty = <dataset>/mav0/cam0
  /// The renderer's options, with a 2-pixel anti-aliasing filter (RenderOptions::footprint_scale)
  /// instead of 1: with the one-pixel box the Pix4D texture aliases and KLT tracks drift by
  /// 0.44 px over 80 frames at 25 m/s (pixel locking, always against the motion); with 2 the
  /// drift is 0.04 px and the track error 0.07 px rms per axis after 80 frames (0.09 with 1.5).
  RenderOptions render = AntiAliasedRenderOptions();
  FrontEndOptions frontend;
  /// Feed the KLT the camera rotation between frames integrated from the dataset's gyro,
  /// R_C1C0 = R_CB Exp(-∫ω dt) R_CBᵀ, with the raw (bias-uncorrected) rates: no truth is used.
  bool use_gyro_prior = true;
  /// Pixel noise per axis the filter assumes for the KLT tracks (replaces the dataset's
  /// pixel_sigma_px). 1.0 px: KLT on rendered 640×480 images tracks to a few tenths of a pixel
  /// frame to frame, but the error accumulates along a track (drift of the template), so the
  /// rendered flights use more than the 0.7 px of the simulated landmarks.
  double pixel_sigma_px = 1.0;

  template <class V>
  void Visit(V& v) {
    v("source", source,
      "auto (folder when the dataset has cam0 images and no features, else none) | none (the "
      "dataset's frames) | render (from the truth) | folder (cam0 images)");
    v("folder", folder, "source = folder: EuRoC cam0 folder; empty = <dataset>/mav0/cam0");
    v("render", render, "image renderer (source = render)");
    v("frontend", frontend, "KLT front end");
    v("use_gyro_prior", use_gyro_prior,
      "rotation prior for the KLT from the raw gyro between frames");
    v("pixel_sigma_px", pixel_sigma_px, "pixel noise per axis assumed for the tracks, px");
  }
  /// Throws InputError naming "<where>.<field>".
  void Validate(const std::string& where) const;
};

}  // namespace vigil
