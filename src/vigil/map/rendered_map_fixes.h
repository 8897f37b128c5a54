// Map fixes of a simulated flight (issue 13): the camera's images rendered from the truth at
// map.matcher.rate_hz (images.render: world, texture, sensor noise and gain; sim.camera_sim's
// camera), each matched against the map (map.source, map.degraded) with the navigator's newest
// output as the prior, the fixes pushed by the run loop. Keeps, for evaluation only, the error of
// every fix against the truth of its image, so that the share of wrong matches the filter
// accepted can be told (MapFixStats).
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vigil/map/map_matcher.h"
#include "vigil/pipeline/config.h"
#include "vigil/pipeline/map_fix_source.h"
#include "vigil/render/renderer.h"

namespace vigil {

/// What the map matching of a run did.
struct MapFixStats {
  std::string map;                              ///< MapSource::description
  std::int64_t images = 0;                      ///< images rendered for matching
  std::int64_t no_prior = 0;                    ///< before the navigator had an estimate
  std::int64_t matched = 0;                     ///< fixes offered to the filter
  std::map<std::string, std::int64_t> refused;  ///< by MapRefusal name
  /// The filter's verdict on the fixes offered: fused, refused by its χ² gate, refused for
  /// another reason (too late, invalid, not started).
  std::int64_t fused = 0, gated = 0, refused_by_filter = 0;
  /// Fused fixes whose error against the truth exceeds the 3σ-equivalent of the error they state
  /// (eᵀ S⁻¹ e above the χ²(2) quantile 0.9973: 11.8; S = R_xy + σ_georeference² I).
  std::int64_t fused_wrong = 0;
  std::int64_t offered_wrong = 0;  ///< the same among all fixes offered
  double fused_error_rms_m = 0.0;  ///< RMS of the fused fixes' horizontal error, m
  double fix_nees_mean = 0.0;      ///< mean eᵀ R⁻¹ e of the fixes offered (2 if R is right)
  double match_ms_mean = 0.0, match_ms_max = 0.0;  ///< matcher CPU per image, ms
  double render_ms_mean = 0.0;  ///< making the image (not the matcher's cost), ms
};

/// The stats as metrics.json's "map" block (vigil run, the Python module).
nlohmann::json ToJson(const MapFixStats& s);

class RenderedMapFixes : public MapFixSource {
 public:
  /// Throws InputError for bad map options, a missing texture, or map.source geotiff (files are
  /// matched by map/geotiff_map.h; a simulated flight renders the texture).
  explicit RenderedMapFixes(const Config& config);
  ~RenderedMapFixes() override;

  void OnTruth(const TruthSample& truth) override;
  std::vector<MapFix> Poll(TimeNs t_ns, const NavOutput* latest) override;
  void OnUpdate(const UpdateReport& report) override;

  /// The counters so far (means over what was seen).
  MapFixStats stats() const;

 private:
  struct Pending {
    TimeNs t_ns;
    cv::Mat image;
    TruthSample truth;
  };
  struct Offered {
    TimeNs t_ns;
    double error_m;
    bool wrong;
  };
  std::unique_ptr<GroundRenderer> renderer_;
  std::unique_ptr<MapMatcher> matcher_;
  TimeNs period_ns_ = 0, next_ns_ = -1;
  std::deque<Pending> pending_;
  std::deque<Offered> offered_;  ///< awaiting the filter's verdict (bounded by the delay window)
  MapFixStats stats_;
  double match_ms_sum_ = 0.0, render_ms_sum_ = 0.0, nees_sum_ = 0.0, fused_sq_sum_ = 0.0;
};

}  // namespace vigil
