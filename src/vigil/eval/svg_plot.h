// A small plotting helper that writes inline SVG for the run report: figures made of panels, each
// with line series, scatter markers, filled bands and reference lines, axes with "nice" ticks, a
// legend per figure, and decimation that keeps the extremes of each bucket. Styles vary colour,
// dash pattern and marker so that lines stay distinguishable when printed in grey-scale.
// The output contains no script and no external reference (not even an xmlns URL).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace vigil::svg {

enum class Marker { kNone, kCircle, kSquare, kTriangle, kDiamond, kCross, kPlus };

struct Style {
  std::string color = "#000000";
  std::string dash;    ///< SVG stroke-dasharray ("6 3"); empty: solid
  double width = 1.5;  ///< stroke width, px
  Marker marker = Marker::kNone;
  int marker_count = 7;       ///< markers spread along a line series
  double marker_phase = 0.0;  ///< in [0, 1): shifts the markers so overlaid lines differ
  double marker_size = 3.6;   ///< marker radius, px
};

/// A polyline in data coordinates; a non-finite point breaks the line (or is skipped).
struct Series {
  std::string name;  ///< legend entry; empty: none
  std::vector<double> x, y;
  Style style;
  bool draw_line = true;  ///< false: a scatter, one marker per point
};

/// A filled region between lo(x) and hi(x); non-finite points split it.
struct Band {
  std::string name;
  std::vector<double> x, lo, hi;
  std::string color = "#888888";
  double opacity = 0.2;
};

/// A horizontal (y = value) or vertical (x = value) line across the panel.
struct RefLine {
  std::string name;
  bool horizontal = true;
  double value = 0.0;
  Style style;
};

struct Panel {
  std::string title;
  std::string x_label;  ///< with its unit, e.g. "time (s)"
  std::string y_label;
  std::vector<Band> bands;
  std::vector<Series> series;
  std::vector<RefLine> lines;
  bool log_y = false;                  ///< logarithmic y axis (values <= 0 are not drawn)
  std::optional<double> y_min, y_max;  ///< override the data range (lines are clipped)
  std::optional<double> x_min, x_max;
  std::string empty_note = "no data";  ///< shown when the panel has nothing to draw
};

struct Figure {
  std::string id;  ///< unique within the HTML document; clip-path ids derive from it
  std::string title;
  int columns = 1;
  double panel_width = 420.0;   ///< px
  double panel_height = 260.0;  ///< px
  std::vector<Panel> panels;
};

/// One <svg> element holding the figure's title, legend and panels.
std::string RenderFigure(const Figure& figure);

/// Roughly `target` ticks covering [lo, hi] at a step of 1, 2 or 5 × 10^k (the first tick is
/// at or below lo, the last at or above hi).
std::vector<double> NiceTicks(double lo, double hi, int target);

/// A tick label with as many decimals as the tick step needs ("0.25", "1500", "-3").
std::string FormatTick(double value, double step);

/// Compact number with `significant` digits ("0.01234", "1.5e6"); "n/a" for NaN, "inf"/"-inf".
std::string FormatNumber(double value, int significant = 4);

/// Escapes & < > " ' for HTML/XML text and attributes.
std::string EscapeXml(const std::string& text);

/// Indices (ascending) of at most max_points of n samples: the first and the last, plus for each
/// of equal index buckets the samples holding the minimum and maximum of every channel, so that
/// peaks survive. Channels must have n values; non-finite values are kept (they break lines).
std::vector<std::size_t> DecimateIndices(std::size_t n, std::size_t max_points,
                                         const std::vector<const std::vector<double>*>& channels);

/// Keeps at most max_points points of a series (extremes of y; of x too when `parametric`, e.g.
/// a trajectory whose x is not monotonic).
void Decimate(Series& series, std::size_t max_points, bool parametric = false);
/// Keeps at most max_points points of a band (extremes of lo and hi).
void Decimate(Band& band, std::size_t max_points);

}  // namespace vigil::svg
