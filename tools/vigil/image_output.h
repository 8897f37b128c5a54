// Outputs of an image-pipeline run for the CLI: images.json (front-end and image timings, track
// counters and the track-length distribution, the pipeline's real-time factor) and the short table
// `vigil run` prints.
#pragma once

#include <string>

#include "vigil/imaging/image_pipeline.h"

namespace vigil::cli {

/// Writes `path`; throws InputError when it cannot be written.
void WriteImageRunJson(const ImageRun& run, const std::string& path);

/// A few lines: frames, front-end ms per frame (mean / p99), image ms, tracks, real-time factor.
std::string ImageRunTable(const ImageRun& run);

}  // namespace vigil::cli
