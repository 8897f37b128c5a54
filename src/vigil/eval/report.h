// The run report: one self-contained HTML page (inline SVG and CSS; no script, no network, no
// external font or image) that shows a person what a run did: the trajectory with its GPS fixes,
// the drift against distance flown next to the paper's figure, per-axis errors with ±3σ bounds,
// NEES/NIS consistency against χ² bounds, bias estimates against truth, every metric and the
// resolved configuration. Several runs overlay; many seeds of one scenario collapse into a band.
// The page is built as a string; io/report_file.h writes it to a file.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "vigil/eval/run_record.h"

namespace vigil {

struct ReportOptions {
  std::string title = "vigil run report";
  /// The paper's final 2-D drift for the scenario, drawn as a reference line; NaN: none.
  double reference_drift_pct = std::numeric_limits<double>::quiet_NaN();
  std::string reference_label = "paper";
  /// Most points drawn per plotted line (extremes of each bucket are kept); the CSV files of a
  /// run keep every sample.
  int max_points_per_series = 2000;
  /// Many runs of one scenario (e.g. 20 seeds): draw e2d and drift against distance as the
  /// min–max band and the median over runs instead of one line per run.
  bool band = false;

  template <class V>
  void Visit(V& v) {
    v("title", title, "heading of the page");
    v("reference_drift_pct", reference_drift_pct,
      "the paper's final drift for the scenario, %; NaN: no reference line");
    v("reference_label", reference_label, "legend text of the reference line");
    v("max_points_per_series", max_points_per_series, "most points drawn per line (>= 10)");
    v("band", band, "many runs: min–max band and median instead of one line per run");
  }
  /// Throws InputError naming "<where>.<field>" for a bad value.
  void Validate(const std::string& where) const;
};

/// The paper's final drift figure for a scenario name (scenarios.md §4): straight_level 1.0,
/// straight_descending 1.5, zigzag_level 2.5, city_images 4.0 (%); NaN for any other name.
double PaperDriftPct(const std::string& scenario);

/// The report page for one or more runs. Each run's `errors` are used when present, otherwise
/// computed from its truth and estimate (ComputeErrors with the run's g_N). Runs without truth,
/// estimate or updates still give a complete page whose empty plots say so. Throws InputError
/// for invalid options or a truth that is not time-ordered.
std::string BuildReportHtml(const std::vector<RunRecord>& runs, const ReportOptions& options);

}  // namespace vigil
