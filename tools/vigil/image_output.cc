#include "image_output.h"

#include <fmt/format.h>
#include <fstream>
#include <nlohmann/json.hpp>

#include "vigil/core/error.h"
#include "vigil/frontend/track_stats.h"

namespace vigil::cli {
namespace {

nlohmann::json EndCounts(const std::array<std::uint64_t, kNumTrackEnds>& counts) {
  nlohmann::json j;
  for (int r = 0; r < kNumTrackEnds; ++r) j[TrackEndName(static_cast<TrackEnd>(r))] = counts[r];
  return j;
}

std::uint64_t Sum(const std::array<std::uint64_t, kNumTrackEnds>& counts) {
  std::uint64_t n = 0;
  for (const std::uint64_t c : counts) n += c;
  return n;
}

bool HasTracks(const std::vector<std::uint64_t>& histogram) {
  for (const std::uint64_t c : histogram) {
    if (c > 0) return true;
  }
  return false;
}

}  // namespace

void WriteImageRunJson(const ImageRun& run, const std::string& path) {
  const ImagePipelineStats& s = run.images;
  nlohmann::json j;
  j["source"] = s.source;
  j["frames"] = s.frames;
  j["frames_without_features"] = s.frames_without_features;
  j["observations"] = s.observations;
  j["image_s"] = s.image_s;
  j["image_ms_mean"] = s.image_ms_mean;
  j["frontend_s"] = s.frontend_s;
  j["frontend_ms_mean"] = s.frontend_ms_mean;
  j["frontend_ms_p99"] = s.frontend_ms_p99;
  j["filter_s"] = run.record.metrics.wall_s;
  j["flight_s"] = run.record.metrics.flight_s;
  j["realtime_factor"] = run.realtime_factor;
  j["pixel_sigma_px"] = s.pixel_sigma_px;
  nlohmann::json t;
  t["started"] = s.tracks.tracks_started;
  t["textureless_frames"] = s.tracks.textureless_frames;
  t["ended"] = EndCounts(s.tracks.ended);
  t["corrupted"] = s.tracks.corrupted;
  t["corrupted_ended"] = EndCounts(s.tracks.corrupted_ended);
  t["corrupted_rejected_fraction"] = s.tracks.corrupted > 0
                                         ? static_cast<double>(Sum(s.tracks.corrupted_ended)) /
                                               static_cast<double>(s.tracks.corrupted)
                                         : 0.0;
  j["tracks"] = t;
  j["track_length_histogram"] = s.track_lengths;
  if (HasTracks(s.track_lengths)) {
    const TrackLengthDistribution d = SummariseTrackLengths(s.track_lengths);
    j["track_lengths"] = {{"tracks", d.tracks}, {"mean", d.mean}, {"median", d.median},
                          {"p10", d.p10},       {"p90", d.p90},   {"max", d.max}};
    j["track_lengths_markdown"] = TrackLengthMarkdown(d);
  }
  std::ofstream out(path);
  if (!out) throw InputError(path + ": cannot write");
  out << j.dump(2) << "\n";
  out.flush();
  if (!out) throw InputError(path + ": write error");
}

std::string ImageRunTable(const ImageRun& run) {
  const ImagePipelineStats& s = run.images;
  std::string out;
  out += fmt::format("  {:<28}{:>12}\n", "image frames (" + s.source + ")", s.frames);
  out += fmt::format("  {:<28}{:>12}\n", "front end ms mean / p99",
                     fmt::format("{:.2f} / {:.2f}", s.frontend_ms_mean, s.frontend_ms_p99));
  out +=
      fmt::format("  {:<28}{:>12}\n", "image ms per frame", fmt::format("{:.1f}", s.image_ms_mean));
  std::string lengths = "n/a";
  if (HasTracks(s.track_lengths)) {
    const TrackLengthDistribution d = SummariseTrackLengths(s.track_lengths);
    lengths = fmt::format("{} / {:.1f}", d.tracks, d.mean);
  }
  out += fmt::format("  {:<28}{:>12}\n", "tracks / mean length", lengths);
  out += fmt::format("  {:<28}{:>12}\n", "real-time factor (no images)",
                     fmt::format("{:.1f}x", run.realtime_factor));
  return out;
}

}  // namespace vigil::cli
