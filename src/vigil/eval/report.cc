#include "vigil/eval/report.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "vigil/core/chi2.h"
#include "vigil/core/error.h"
#include "vigil/core/stats.h"
#include "vigil/core/units.h"
#include "vigil/eval/metrics.h"
#include "vigil/eval/svg_plot.h"

namespace vigil {
namespace {

using svg::Band;
using svg::Figure;
using svg::Marker;
using svg::Panel;
using svg::RefLine;
using svg::Series;
using svg::Style;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kTruthColor = "#000000";
const char* const kReferenceColor = "#555555";

/// Run k's style: colour, dash pattern and marker all change, so that lines remain apart in
/// grey-scale (Okabe–Ito colours, readable by colour-blind readers).
Style RunStyle(std::size_t k) {
  static const char* const kColors[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                        "#E69F00", "#56B4E9", "#7F3C8D", "#8C6D31"};
  static const char* const kDashes[] = {"", "7 3", "2 2", "9 3 2 3", "4 2 1 2", "12 4"};
  static const Marker kMarkers[] = {Marker::kCircle,  Marker::kSquare, Marker::kTriangle,
                                    Marker::kDiamond, Marker::kPlus,   Marker::kCross};
  Style s;
  s.color = kColors[k % 8];
  s.dash = kDashes[k % 6];
  s.marker = kMarkers[k % 6];
  s.width = 1.5;
  s.marker_phase = std::fmod(0.17 * static_cast<double>(k), 1.0);
  return s;
}

Style TruthStyle() {
  Style s;
  s.color = kTruthColor;
  s.dash = "5 3";
  s.width = 1.3;
  return s;
}

Style ReferenceStyle() {
  Style s;
  s.color = kReferenceColor;
  s.dash = "10 3 2 3";
  s.width = 1.4;
  return s;
}

Style BoundStyle() {
  Style s;
  s.color = "#444444";
  s.dash = "3 3";
  s.width = 1.2;
  return s;
}

Style GpsLossStyle() {
  Style s;
  s.color = "#B00000";
  s.dash = "1 2";
  s.width = 1.4;
  return s;
}

/// How the world frame's axes are named and which two span the horizontal plane.
struct WorldAxes {
  std::array<std::string, 3> component;
  int plot_x = 1, plot_y = 0;  // trajectory plot: east on x and north on y for NED
};

WorldAxes AxesFor(const Eigen::Vector3d& g_N) {
  WorldAxes w;
  int down = 2;
  g_N.cwiseAbs().maxCoeff(&down);
  if (down == 2 && g_N.z() > 0.0) {
    w.component[0] = "north";
    w.component[1] = "east";
    w.component[2] = "down";
    w.plot_x = 1;
    w.plot_y = 0;
    return w;
  }
  w.component[0] = "x";
  w.component[1] = "y";
  w.component[2] = "z";
  w.plot_x = down == 0 ? 1 : 0;
  w.plot_y = down == 2 ? 1 : 2;
  return w;
}

/// One run prepared for plotting.
struct RunView {
  const RunRecord* run = nullptr;
  std::vector<ErrorSample> computed;  // used when the record carries no errors
  const std::vector<ErrorSample>* errors = nullptr;
  TimeNs t0 = 0;
  double t_loss_s = kNaN;  // since t0
  std::string name;
  Style style;
  WorldAxes axes;

  double Seconds(TimeNs t) const { return ToSeconds(t - t0); }
};

std::vector<RunView> Prepare(const std::vector<RunRecord>& runs) {
  std::vector<RunView> views(runs.size());
  for (std::size_t k = 0; k < runs.size(); ++k) {
    RunView& v = views[k];
    const RunRecord& r = runs[k];
    v.run = &r;
    if (!r.errors.empty()) {
      v.errors = &r.errors;
    } else {
      v.computed = ComputeErrors(r.truth, r.estimate, r.g_N);
      v.errors = &v.computed;
    }
    if (!r.truth.empty()) {
      v.t0 = r.truth.front().t_ns;
    } else if (!r.estimate.empty()) {
      v.t0 = r.estimate.front().t_ns;
    }
    v.t_loss_s = r.metrics.gps_loss_t_s;
    v.name = !r.label.empty()      ? r.label
             : !r.scenario.empty() ? r.scenario
                                   : "run " + std::to_string(k + 1);
    v.style = RunStyle(k);
    v.axes = AxesFor(r.g_N);
  }
  return views;
}

std::size_t PointsPerLine(const ReportOptions& o, std::size_t runs) {
  const std::size_t max_points = static_cast<std::size_t>(o.max_points_per_series);
  if (runs <= 1) return max_points;
  return std::min(max_points, std::max<std::size_t>(200, max_points / runs));
}

/// Linear interpolation of y(x) for non-decreasing xs; NaN outside [xs.front(), xs.back()].
double InterpolateAt(const std::vector<double>& xs, const std::vector<double>& ys, double x) {
  if (xs.empty() || x < xs.front() || x > xs.back()) return kNaN;
  const auto it = std::upper_bound(xs.begin(), xs.end(), x);
  if (it == xs.end()) return ys.back();
  const std::size_t j = static_cast<std::size_t>(it - xs.begin());
  const std::size_t i = j - 1;
  const double span = xs[j] - xs[i];
  if (!(span > 0.0)) return ys[i];
  const double f = (x - xs[i]) / span;
  return (1.0 - f) * ys[i] + f * ys[j];
}

/// Path length at the GPS loss (the first error sample at or after it), NaN when not lost.
double DistanceAtLoss(const RunView& v) {
  if (!std::isfinite(v.t_loss_s)) return kNaN;
  const TimeNs t_loss = v.t0 + FromSeconds(v.t_loss_s);
  for (const ErrorSample& e : *v.errors) {
    if (e.t_ns >= t_loss) return e.d_m;
  }
  return kNaN;
}

void AddGpsLossLine(Panel& p, double value) {
  if (!std::isfinite(value)) return;
  RefLine l;
  l.name = "GPS lost";
  l.horizontal = false;
  l.value = value;
  l.style = GpsLossStyle();
  p.lines.push_back(l);
}

/// A ±3σ region: filled for a single run; for overlaid runs only its edges, thin, in the run's
/// colour and dash (overlapping fills would hide each other).
void AddSigma(Panel& p, Band b, const Style& run_style, bool filled, std::size_t n_line) {
  svg::Decimate(b, n_line);
  if (filled) {
    p.bands.push_back(std::move(b));
    return;
  }
  Series hi, lo;
  hi.name = lo.name = b.name;
  hi.style = run_style;
  hi.style.width = 0.8;
  hi.style.marker = Marker::kNone;
  lo.style = hi.style;
  hi.x = b.x;
  lo.x = std::move(b.x);
  hi.y = std::move(b.hi);
  lo.y = std::move(b.lo);
  p.series.push_back(std::move(hi));
  p.series.push_back(std::move(lo));
}

// ---------------------------------------------------------------------------------------------
// Figures

Figure TrajectoryFigure(const std::vector<RunView>& views, const ReportOptions& o) {
  Figure f;
  f.id = "traj";
  f.title = "Horizontal trajectory";
  f.panel_width = 760;
  f.panel_height = 520;
  Panel p;
  const WorldAxes& ax = views.empty() ? AxesFor(Eigen::Vector3d(0, 0, 9.81)) : views[0].axes;
  p.x_label = ax.component[ax.plot_x] + " (m)";
  p.y_label = ax.component[ax.plot_y] + " (m)";
  p.title = "true and estimated position, seen from above";
  p.empty_note = "no truth and no estimate";
  const std::size_t n_line = PointsPerLine(o, views.size());
  std::vector<std::string> truth_scenarios;
  for (const RunView& v : views) {
    const RunRecord& r = *v.run;
    const bool new_truth = std::find(truth_scenarios.begin(), truth_scenarios.end(), r.scenario) ==
                           truth_scenarios.end();
    if (!r.truth.empty() && new_truth) {
      truth_scenarios.push_back(r.scenario);
      Series s;
      s.name = truth_scenarios.size() == 1 ? "truth" : "truth (" + r.scenario + ")";
      s.style = TruthStyle();
      if (truth_scenarios.size() > 1) s.style.dash = "2 4";
      for (const TruthSample& t : r.truth) {
        s.x.push_back(t.p_NB[ax.plot_x]);
        s.y.push_back(t.p_NB[ax.plot_y]);
      }
      svg::Decimate(s, static_cast<std::size_t>(o.max_points_per_series), true);
      p.series.push_back(std::move(s));
    }
    Series s;
    s.name = views.size() == 1 ? "estimate" : "estimate: " + v.name;
    s.style = v.style;
    for (const EstimateSample& e : r.estimate) {
      s.x.push_back(e.p_NB[ax.plot_x]);
      s.y.push_back(e.p_NB[ax.plot_y]);
    }
    svg::Decimate(s, n_line, true);
    p.series.push_back(std::move(s));
  }
  // GPS fixes, marked at the estimate's position at the fix time; and the GPS-loss point.
  const std::size_t runs_with_fixes = std::min<std::size_t>(views.size(), o.band ? 1 : 3);
  for (std::size_t k = 0; k < runs_with_fixes; ++k) {
    const RunView& v = views[k];
    const auto& est = v.run->estimate;
    if (est.empty()) continue;
    const auto position_at = [&](TimeNs t) {
      auto it = std::lower_bound(est.begin(), est.end(), t,
                                 [](const EstimateSample& e, TimeNs x) { return e.t_ns < x; });
      if (it == est.end()) --it;
      if (it != est.begin() && (t - std::prev(it)->t_ns) < (it->t_ns - t)) --it;
      return it->p_NB;
    };
    Series acc, rej;
    acc.draw_line = rej.draw_line = false;
    acc.name = views.size() == 1 ? "GPS fix accepted" : "GPS fix accepted: " + v.name;
    rej.name = views.size() == 1 ? "GPS fix rejected" : "GPS fix rejected: " + v.name;
    acc.style.marker_size = rej.style.marker_size = 2.6;
    acc.style.color = "#009E73";
    acc.style.marker = k == 0 ? Marker::kCircle : k == 1 ? Marker::kSquare : Marker::kTriangle;
    rej.style.color = "#D00000";
    rej.style.marker = k == 0 ? Marker::kCross : Marker::kPlus;
    for (const UpdateReport& u : v.run->updates) {
      if (u.kind != MeasurementKind::kGpsPosition) continue;
      const Eigen::Vector3d p_NB = position_at(u.t_ns);
      Series& s = u.accepted ? acc : rej;
      s.x.push_back(p_NB[ax.plot_x]);
      s.y.push_back(p_NB[ax.plot_y]);
    }
    // Markers are larger than line points: a quarter of the budget, spread uniformly.
    for (Series* s : {&acc, &rej}) {
      const std::size_t cap = std::max<std::size_t>(50, o.max_points_per_series / 4);
      if (s->x.size() > cap) {
        Series t = *s;
        t.x.clear();
        t.y.clear();
        for (std::size_t i = 0; i < cap; ++i) {
          const std::size_t j = i * (s->x.size() - 1) / (cap - 1);
          t.x.push_back(s->x[j]);
          t.y.push_back(s->y[j]);
        }
        *s = std::move(t);
      }
      if (!s->x.empty()) p.series.push_back(std::move(*s));
    }
  }
  for (const RunView& v : views) {
    if (!std::isfinite(v.t_loss_s)) continue;
    const TimeNs t_loss = v.t0 + FromSeconds(v.t_loss_s);
    const auto& truth = v.run->truth;
    const auto& est = v.run->estimate;
    Eigen::Vector3d p_NB;
    if (!truth.empty()) {
      auto it = std::lower_bound(truth.begin(), truth.end(), t_loss,
                                 [](const TruthSample& s, TimeNs x) { return s.t_ns < x; });
      if (it == truth.end()) --it;
      p_NB = it->p_NB;
    } else if (!est.empty()) {
      auto it = std::lower_bound(est.begin(), est.end(), t_loss,
                                 [](const EstimateSample& s, TimeNs x) { return s.t_ns < x; });
      if (it == est.end()) --it;
      p_NB = it->p_NB;
    } else {
      continue;
    }
    Series s;
    s.name = "GPS lost (t = " + svg::FormatNumber(v.t_loss_s, 4) + " s)";
    s.draw_line = false;
    s.style.color = "#B00000";
    s.style.marker = Marker::kDiamond;
    s.x.push_back(p_NB[ax.plot_x]);
    s.y.push_back(p_NB[ax.plot_y]);
    p.series.push_back(std::move(s));
    break;  // one marker: runs of one scenario lose GPS at the same point
  }
  f.panels.push_back(std::move(p));
  return f;
}

Figure DistanceFigure(const std::vector<RunView>& views, const ReportOptions& o) {
  Figure f;
  f.id = "dist";
  f.title = "Horizontal error and drift against distance flown";
  f.columns = 2;
  f.panel_width = 630;
  f.panel_height = 320;
  Panel e2d, drift;
  e2d.title = "horizontal error e2d";
  e2d.x_label = "distance flown (m)";
  e2d.y_label = "e2d (m)";
  drift.title = "drift = 100 · e2d / distance";
  drift.x_label = "distance flown (m)";
  drift.y_label = "drift (%)";
  e2d.empty_note = drift.empty_note = "no truth: no error";
  e2d.y_min = drift.y_min = 0.0;

  const std::size_t n_line = PointsPerLine(o, views.size());
  double d_final_max = 0.0;
  double d_common = std::numeric_limits<double>::infinity();
  bool any = false;
  for (const RunView& v : views) {
    if (v.errors->empty()) continue;
    any = true;
    d_final_max = std::max(d_final_max, v.errors->back().d_m);
    d_common = std::min(d_common, v.errors->back().d_m);
  }
  const bool band = o.band && views.size() > 1 && any && d_common > 0.0;
  double drift_max = 0.0;  // drift range ignores the first tenth of the path (d → 0 blows up)
  double e2d_max = 0.0;
  if (band) {
    const std::size_t n = std::max<std::size_t>(20, std::min<std::size_t>(1000, n_line));
    std::vector<double> grid(n);
    for (std::size_t i = 0; i < n; ++i) grid[i] = d_common * static_cast<double>(i) / (n - 1);
    std::vector<std::vector<double>> e_runs;
    for (const RunView& v : views) {
      if (v.errors->empty()) continue;
      std::vector<double> d, e;
      for (const ErrorSample& s : *v.errors) {
        d.push_back(s.d_m);
        e.push_back(s.e2d_m);
      }
      std::vector<double> on_grid(n);
      for (std::size_t i = 0; i < n; ++i) on_grid[i] = InterpolateAt(d, e, grid[i]);
      e_runs.push_back(std::move(on_grid));
    }
    const std::string count = std::to_string(e_runs.size());
    Band eb, db;
    eb.name = "min–max of " + count + " runs";
    eb.color = RunStyle(0).color;
    eb.opacity = 0.25;
    db = eb;
    Series em, dm;
    em.name = "median of " + count + " runs";
    em.style = RunStyle(0);
    em.style.marker_count = 0;
    em.style.marker = Marker::kNone;
    dm.name = em.name;
    dm.style = em.style;
    for (std::size_t i = 0; i < n; ++i) {
      std::vector<double> e_at, d_at;
      for (const auto& r : e_runs) {
        if (!std::isfinite(r[i])) continue;
        e_at.push_back(r[i]);
        if (grid[i] >= 1e-9) d_at.push_back(100.0 * r[i] / grid[i]);
      }
      const auto lo = [](const std::vector<double>& v) {
        return v.empty() ? kNaN : *std::min_element(v.begin(), v.end());
      };
      const auto hi = [](const std::vector<double>& v) {
        return v.empty() ? kNaN : *std::max_element(v.begin(), v.end());
      };
      eb.x.push_back(grid[i]);
      eb.lo.push_back(lo(e_at));
      eb.hi.push_back(hi(e_at));
      em.x.push_back(grid[i]);
      em.y.push_back(Median(e_at));
      db.x.push_back(grid[i]);
      db.lo.push_back(lo(d_at));
      db.hi.push_back(hi(d_at));
      dm.x.push_back(grid[i]);
      dm.y.push_back(Median(d_at));
      if (grid[i] >= 0.1 * d_common && !d_at.empty()) drift_max = std::max(drift_max, hi(d_at));
    }
    for (double e : eb.hi) {
      if (std::isfinite(e)) e2d_max = std::max(e2d_max, e);
    }
    e2d.bands.push_back(std::move(eb));
    drift.bands.push_back(std::move(db));
    e2d.series.push_back(std::move(em));
    drift.series.push_back(std::move(dm));
  } else {
    for (const RunView& v : views) {
      if (v.errors->empty()) continue;
      Series se, sd;
      se.name = sd.name = views.size() == 1 ? "estimate" : v.name;
      se.style = sd.style = v.style;
      const double d_end = v.errors->back().d_m;
      for (const ErrorSample& s : *v.errors) {
        se.x.push_back(s.d_m);
        se.y.push_back(s.e2d_m);
        e2d_max = std::max(e2d_max, s.e2d_m);
        sd.x.push_back(s.d_m);
        sd.y.push_back(s.drift_pct);
        if (s.d_m >= 0.1 * d_end && std::isfinite(s.drift_pct)) {
          drift_max = std::max(drift_max, s.drift_pct);
        }
      }
      svg::Decimate(se, n_line);
      svg::Decimate(sd, n_line);
      e2d.series.push_back(std::move(se));
      drift.series.push_back(std::move(sd));
    }
  }
  const double ref = o.reference_drift_pct;
  if (std::isfinite(ref) && any) {
    const std::string name = o.reference_label + ": " + svg::FormatNumber(ref, 3) + " %";
    RefLine l;
    l.name = name;
    l.value = ref;
    l.style = ReferenceStyle();
    drift.lines.push_back(l);
    Series s;
    s.name = name + " of distance";
    s.style = ReferenceStyle();
    s.style.dash = "10 3 2 3 2 3";
    s.x = {0.0, d_final_max};
    s.y = {0.0, ref / 100.0 * d_final_max};
    e2d.series.push_back(std::move(s));
    drift_max = std::max(drift_max, 1.3 * ref);
    // The sloped reference may dwarf a small error: keep the error readable, and at least the
    // first part of the reference visible.
    const double ref_end = ref / 100.0 * d_final_max;
    if (ref_end > 1.5 * e2d_max) e2d.y_max = 1.15 * std::max(e2d_max, 0.3 * ref_end);
  }
  if (drift_max > 0.0) drift.y_max = 1.1 * drift_max;
  if (!views.empty()) {
    AddGpsLossLine(e2d, DistanceAtLoss(views[0]));
    AddGpsLossLine(drift, DistanceAtLoss(views[0]));
  }
  f.panels.push_back(std::move(e2d));
  f.panels.push_back(std::move(drift));
  return f;
}

/// Three panels (one per axis) of an error with its ±3σ band, against time.
template <class ErrorOf, class SigmaOf>
Figure AxisErrorFigure(const std::vector<RunView>& views, const ReportOptions& o,
                       const std::string& id, const std::string& title, const std::string& what,
                       const std::string& unit, double scale, bool body_axes, ErrorOf error_of,
                       SigmaOf sigma_of) {
  Figure f;
  f.id = id;
  f.title = title;
  f.columns = 3;
  const std::size_t n_line = PointsPerLine(o, views.size());
  const bool draw_sigma = views.size() <= 3;
  static const char* const kBodyAxes[] = {"x_B", "y_B", "z_B"};
  for (int axis = 0; axis < 3; ++axis) {
    Panel p;
    const std::string component =
        body_axes ? std::string("about ") + kBodyAxes[axis]
                  : (views.empty() ? AxesFor(Eigen::Vector3d(0, 0, 9.81)) : views[0].axes)
                        .component[axis];
    p.title = what + " " + component;
    p.x_label = "time (s)";
    p.y_label = what + " (" + unit + ")";
    p.empty_note = "no truth: no error";
    for (const RunView& v : views) {
      if (v.errors->empty()) continue;
      Series s;
      s.name = views.size() == 1 ? "error (estimate − truth)" : v.name;
      s.style = v.style;
      Band b;
      b.name = views.size() == 1 ? "±3σ (filter)" : "±3σ: " + v.name;
      b.color = v.style.color;
      b.opacity = 0.18;
      for (const ErrorSample& e : *v.errors) {
        const double t = v.Seconds(e.t_ns);
        s.x.push_back(t);
        s.y.push_back(scale * error_of(e)[axis]);
        const double sigma = scale * sigma_of(e)[axis];
        b.x.push_back(t);
        b.lo.push_back(-3.0 * sigma);
        b.hi.push_back(3.0 * sigma);
      }
      svg::Decimate(s, n_line);
      p.series.push_back(std::move(s));
      if (draw_sigma) AddSigma(p, std::move(b), v.style, views.size() == 1, n_line);
    }
    if (!views.empty()) AddGpsLossLine(p, views[0].t_loss_s);
    f.panels.push_back(std::move(p));
  }
  return f;
}

Figure ConsistencyFigure(const std::vector<RunView>& views, const ReportOptions& o) {
  Figure f;
  f.id = "cons";
  f.title = "Consistency: NEES and GPS NIS against χ² bounds";
  f.columns = 3;
  const std::size_t n_line = PointsPerLine(o, views.size());
  Panel pos, att, nis;
  pos.title = "position NEES (3 dof)";
  att.title = "attitude NEES (3 dof)";
  nis.title = "GPS position NIS";
  pos.x_label = att.x_label = nis.x_label = "time (s)";
  pos.y_label = att.y_label = "NEES (–)";
  nis.y_label = "NIS (–)";
  pos.log_y = att.log_y = nis.log_y = true;
  pos.empty_note = att.empty_note = "no truth or no covariance";
  nis.empty_note = "no GPS position update";
  for (const RunView& v : views) {
    Series sp, sa;
    sp.name = sa.name = views.size() == 1 ? "NEES" : v.name;
    sp.style = sa.style = v.style;
    for (const ErrorSample& e : *v.errors) {
      const double t = v.Seconds(e.t_ns);
      sp.x.push_back(t);
      sp.y.push_back(e.nees_pos);
      sa.x.push_back(t);
      sa.y.push_back(e.nees_att);
    }
    svg::Decimate(sp, n_line);
    svg::Decimate(sa, n_line);
    if (!sp.x.empty()) pos.series.push_back(std::move(sp));
    if (!sa.x.empty()) att.series.push_back(std::move(sa));
  }
  int gps_dof = 3;
  for (std::size_t k = 0; k < views.size(); ++k) {
    const RunView& v = views[k];
    Series acc, rej;
    acc.draw_line = rej.draw_line = false;
    acc.name = views.size() == 1 ? "NIS, accepted" : "NIS accepted: " + v.name;
    rej.name = views.size() == 1 ? "NIS, rejected" : "NIS rejected: " + v.name;
    acc.style.color = v.style.color;
    acc.style.marker = v.style.marker == Marker::kCross ? Marker::kCircle : v.style.marker;
    rej.style.color = "#D00000";
    rej.style.marker = Marker::kCross;
    for (const UpdateReport& u : v.run->updates) {
      if (u.kind != MeasurementKind::kGpsPosition) continue;
      if (u.dof > 0) gps_dof = u.dof;
      Series& s = u.accepted ? acc : rej;
      s.x.push_back(v.Seconds(u.t_ns));
      s.y.push_back(u.nis);
    }
    const std::size_t cap = std::max<std::size_t>(50, o.max_points_per_series / 4);
    for (Series* s : {&acc, &rej}) {
      if (s->x.size() > cap) svg::Decimate(*s, cap);
      if (!s->x.empty()) nis.series.push_back(std::move(*s));
    }
  }
  const auto bounds = [](Panel& p, double dof) {
    for (double q : {0.025, 0.975}) {
      RefLine l;
      l.name = "χ²(" + svg::FormatNumber(dof, 3) + ") 95 % bounds, one run";
      l.value = ChiSquareQuantile(q, dof);
      l.style = BoundStyle();
      p.lines.push_back(l);
    }
    RefLine mean;
    mean.name = "expected value (dof)";
    mean.value = dof;
    mean.style = BoundStyle();
    mean.style.dash = "";
    mean.style.width = 0.8;
    p.lines.push_back(mean);
  };
  // The NIS panel shares the time axis of the NEES panels, though GPS may stop early.
  double t_end = 0.0;
  for (const RunView& v : views) {
    if (!v.run->estimate.empty()) t_end = std::max(t_end, v.Seconds(v.run->estimate.back().t_ns));
  }
  if (t_end > 0.0) {
    nis.x_min = 0.0;
    nis.x_max = t_end;
  }
  bounds(pos, 3.0);
  bounds(att, 3.0);
  bounds(nis, gps_dof);
  if (!views.empty()) {
    AddGpsLossLine(pos, views[0].t_loss_s);
    AddGpsLossLine(att, views[0].t_loss_s);
  }
  f.panels.push_back(std::move(pos));
  f.panels.push_back(std::move(att));
  f.panels.push_back(std::move(nis));
  return f;
}

/// GPS integrity timeline (math.md §7.2): T1, T2 and T3 per fix against their thresholds, with
/// the fixes held back (suspect) and rejected marked on each panel, and the attack span.
Figure IntegrityFigure(const std::vector<RunView>& views, const ReportOptions& o) {
  Figure f;
  f.id = "integ";
  f.title = "GPS integrity: test statistics against thresholds, decisions per fix";
  f.columns = 3;
  Panel t1, t2, t3;
  t1.title = "T1 snapshot NIS vs. VIO monitor";
  t2.title = "T2 increment NIS (one per window)";
  t3.title = "T3 CUSUM of aided innovations";
  t1.x_label = t2.x_label = t3.x_label = "time (s)";
  t1.y_label = t2.y_label = "χ² statistic (–)";
  t3.y_label = "CUSUM (–)";
  t1.log_y = t2.log_y = true;
  t1.empty_note = t2.empty_note = t3.empty_note = "not evaluated";
  const std::size_t cap =
      std::max<std::size_t>(50, static_cast<std::size_t>(o.max_points_per_series));
  const IntegrityRecord* thresholds = nullptr;
  for (std::size_t k = 0; k < views.size(); ++k) {
    const RunView& v = views[k];
    if (v.run->integrity.empty()) continue;
    if (!thresholds) thresholds = &v.run->integrity.front();
    const std::string suffix = views.size() == 1 ? "" : ": " + v.name;
    Series s1, s2, s3, held1, rej1, rej3;
    s1.name = "T1" + suffix;
    s2.name = "T2" + suffix;
    s3.name = "T3" + suffix;
    s1.style = s2.style = s3.style = v.style;
    s1.style.marker = s3.style.marker = Marker::kNone;
    s2.draw_line = false;
    held1.draw_line = rej1.draw_line = rej3.draw_line = false;
    held1.name = "held back (suspect)" + suffix;
    rej1.name = "rejected" + suffix;
    held1.style.color = "#E69F00";
    held1.style.marker = Marker::kTriangle;
    rej1.style.color = rej3.style.color = "#D00000";
    rej1.style.marker = rej3.style.marker = Marker::kCross;
    for (const IntegrityRecord& r : v.run->integrity) {
      const double t = v.Seconds(r.t_ns);
      s1.x.push_back(t);
      s1.y.push_back(r.t1);
      if (std::isfinite(r.t2)) {
        s2.x.push_back(t);
        s2.y.push_back(r.t2);
      }
      s3.x.push_back(t);
      s3.y.push_back(r.t3);
      if (r.fuse) continue;
      Series& m = r.state == IntegrityState::kRejected ? rej1 : held1;
      // Invalid fixes have no statistic: drawn at the gate so that they still show.
      m.x.push_back(t);
      m.y.push_back(std::isfinite(r.t1) ? r.t1 : r.t1_gate);
      if (r.state == IntegrityState::kRejected && std::isfinite(r.t3)) {
        rej3.x.push_back(t);
        rej3.y.push_back(r.t3);
      }
    }
    svg::Decimate(s1, cap);
    svg::Decimate(s3, cap);
    for (Series* m : {&held1, &rej1, &rej3, &s2}) {
      if (m->x.size() > cap / 4) svg::Decimate(*m, cap / 4);
    }
    if (!s1.x.empty()) t1.series.push_back(std::move(s1));
    if (!held1.x.empty()) t1.series.push_back(std::move(held1));
    if (!rej1.x.empty()) t1.series.push_back(std::move(rej1));
    if (!s2.x.empty()) t2.series.push_back(std::move(s2));
    if (!s3.x.empty()) t3.series.push_back(std::move(s3));
    if (!rej3.x.empty()) t3.series.push_back(std::move(rej3));
  }
  if (thresholds) {
    const auto line = [](Panel& p, const std::string& name, double value, const std::string& dash) {
      if (!std::isfinite(value)) return;
      RefLine l;
      l.name = name;
      l.value = value;
      l.style = BoundStyle();
      l.style.dash = dash;
      p.lines.push_back(l);
    };
    line(t1, "T1 fusion gate", thresholds->t1_gate, "3 3");
    if (thresholds->t1_threshold != thresholds->t1_gate) {
      line(t1, "T1 spoofing threshold", thresholds->t1_threshold, "");
    }
    line(t2, "T2 threshold", thresholds->t2_threshold, "");
    line(t3, "T3 threshold h", thresholds->t3_threshold, "");
  }
  f.panels.push_back(std::move(t1));
  f.panels.push_back(std::move(t2));
  f.panels.push_back(std::move(t3));
  return f;
}

/// Bias estimates (with ±3σ) against the truth, one panel per body axis.
Figure BiasFigure(const std::vector<RunView>& views, const ReportOptions& o, bool gyro) {
  Figure f;
  f.id = gyro ? "bgyro" : "bacc";
  f.title = gyro ? "Gyroscope bias: estimate and truth" : "Accelerometer bias: estimate and truth";
  f.columns = 3;
  const double scale = gyro ? kRadToDeg : 1.0;
  const std::string unit = gyro ? "deg/s" : "m/s²";
  const std::string symbol = gyro ? "β_ω" : "β_a";
  const std::size_t n_line = PointsPerLine(o, views.size());
  const bool draw_sigma = views.size() <= 3;
  static const char* const kBodyAxes[] = {"x_B", "y_B", "z_B"};
  for (int axis = 0; axis < 3; ++axis) {
    Panel p;
    p.title = symbol + " " + kBodyAxes[axis];
    p.x_label = "time (s)";
    p.y_label = symbol + " (" + unit + ")";
    p.empty_note = "no estimate and no truth";
    std::vector<std::string> truth_scenarios;
    for (const RunView& v : views) {
      const RunRecord& r = *v.run;
      Series s;
      s.name = views.size() == 1 ? "estimate" : v.name;
      s.style = v.style;
      Band b;
      b.name = views.size() == 1 ? "estimate ±3σ" : "±3σ: " + v.name;
      b.color = v.style.color;
      b.opacity = 0.18;
      for (const EstimateSample& e : r.estimate) {
        const double t = v.Seconds(e.t_ns);
        const double value = scale * (gyro ? e.beta_w : e.beta_a)[axis];
        s.x.push_back(t);
        s.y.push_back(value);
        if (e.has_covariance) {
          const double sigma = scale * (gyro ? e.sigma_beta_w : e.sigma_beta_a)[axis];
          b.x.push_back(t);
          b.lo.push_back(value - 3.0 * sigma);
          b.hi.push_back(value + 3.0 * sigma);
        }
      }
      if (draw_sigma && !b.x.empty()) AddSigma(p, std::move(b), v.style, views.size() == 1, n_line);
      svg::Decimate(s, n_line);
      if (!s.x.empty()) p.series.push_back(std::move(s));
      const bool new_truth = std::find(truth_scenarios.begin(), truth_scenarios.end(),
                                       r.scenario) == truth_scenarios.end();
      if (!r.truth.empty() && new_truth) {
        truth_scenarios.push_back(r.scenario);
        Series t;
        t.name = truth_scenarios.size() == 1 ? "truth" : "truth (" + r.scenario + ")";
        t.style = TruthStyle();
        for (const TruthSample& x : r.truth) {
          t.x.push_back(v.Seconds(x.t_ns));
          t.y.push_back(scale * (gyro ? x.beta_w : x.beta_a)[axis]);
        }
        svg::Decimate(t, static_cast<std::size_t>(o.max_points_per_series));
        p.series.push_back(std::move(t));
      }
    }
    if (!views.empty()) AddGpsLossLine(p, views[0].t_loss_s);
    f.panels.push_back(std::move(p));
  }
  return f;
}

// ---------------------------------------------------------------------------------------------
// Tables

struct MetricField {
  const char* name;
  const char* unit;
  const char* doc;
  double value;
  bool integer;
};

std::vector<MetricField> Fields(const Metrics& m) {
  return {
      {"flight_s", "s", "flight time", m.flight_s, false},
      {"distance_m", "m", "horizontal path length of the truth", m.distance_m, false},
      {"gps_loss_t_s", "s", "GPS lost at (n/a: never)", m.gps_loss_t_s, false},
      {"drift_pct_final", "%", "100 e2d(T) / d(T)", m.drift_pct_final, false},
      {"drift_pct_from_gps_loss", "%", "100 e2d(T) / (d(T) − d(t_loss))", m.drift_pct_from_gps_loss,
       false},
      {"e2d_final_m", "m", "final horizontal error", m.e2d_final_m, false},
      {"e2d_max_m", "m", "largest horizontal error", m.e2d_max_m, false},
      {"e3d_final_m", "m", "final 3-D error", m.e3d_final_m, false},
      {"ate_m", "m", "position RMSE, no alignment", m.ate_m, false},
      {"rpe_100m_m", "m", "mean horizontal error growth over 100 m of path", m.rpe_100m_m, false},
      {"nees_pos_mean", "–", "mean position NEES (consistent: 3)", m.nees_pos_mean, false},
      {"nees_att_mean", "–", "mean attitude NEES (consistent: 3)", m.nees_att_mean, false},
      {"nis_gps_mean", "–", "mean NIS of accepted GPS fixes (consistent: dof)", m.nis_gps_mean,
       false},
      {"gps_fixes_accepted", "count", "GPS position fixes fused",
       static_cast<double>(m.gps_fixes_accepted), true},
      {"gps_fixes_rejected", "count", "GPS position fixes rejected",
       static_cast<double>(m.gps_fixes_rejected), true},
      {"wall_s", "s", "wall time of the run", m.wall_s, false},
      {"realtime_factor", "×", "flight time / wall time", m.realtime_factor, false},
      {"gps_attack_detected", "0/1", "an integrity alarm at an attacked fix",
       static_cast<double>(m.gps_attack_detected), true},
      {"gps_detect_delay_s", "s", "first alarm − attack start (n/a: none)", m.gps_detect_delay_s,
       false},
      {"e2d_max_during_attack_m", "m", "largest horizontal error during the attack",
       m.e2d_max_during_attack_m, false},
      {"gps_false_alarms", "count", "integrity alarms at fixes outside any attack",
       static_cast<double>(m.gps_false_alarms), true},
      {"monitor_degraded_s", "s", "time the integrity monitor was unhealthy", m.monitor_degraded_s,
       false},
      {"gps_refused_s", "s", "time GPS fixes were not fused", m.gps_refused_s, false},
      {"integrity_restores", "count", "navigation restored from the monitor",
       static_cast<double>(m.integrity_restores), true},
      {"gps_readmissions", "count", "GPS re-admitted after a declaration",
       static_cast<double>(m.gps_readmissions), true},
  };
}

std::string Cell(const MetricField& f) {
  if (f.integer) return std::to_string(static_cast<long long>(f.value));
  return svg::FormatNumber(f.value, 4);
}

std::string Esc(const std::string& s) { return svg::EscapeXml(s); }

std::string RunsTable(const std::vector<RunView>& views) {
  std::string h =
      "<table class=\"runs\"><tr><th>label</th><th>scenario</th><th>seed</th>"
      "<th>truth samples</th><th>estimate samples</th><th>updates</th></tr>";
  for (const RunView& v : views) {
    const RunRecord& r = *v.run;
    h += "<tr><td><span class=\"sw\" style=\"background:" + v.style.color + "\"></span>" +
         Esc(v.name) + "</td><td>" + Esc(r.scenario) + "</td><td>" + std::to_string(r.seed) +
         "</td><td>" + std::to_string(r.truth.size()) + "</td><td>" +
         std::to_string(r.estimate.size()) + "</td><td>" + std::to_string(r.updates.size()) +
         "</td></tr>";
  }
  return h + "</table>";
}

std::string MetricsTable(const std::vector<RunView>& views, const ReportOptions& o) {
  std::string h;
  if (views.size() == 1) {
    h += "<table class=\"metrics\"><tr><th>metric</th><th>value</th><th>unit</th><th>meaning</th>"
         "</tr>";
    for (const MetricField& f : Fields(views[0].run->metrics)) {
      h += std::string("<tr><td><code>") + f.name + "</code></td><td class=\"num\">" + Cell(f) +
           "</td><td>" + f.unit + "</td><td>" + f.doc + "</td></tr>";
    }
    return h + "</table>";
  }
  h += "<div class=\"scroll\"><table class=\"metrics\"><tr><th>run</th>";
  for (const MetricField& f : Fields(Metrics{})) {
    h += std::string("<th title=\"") + f.doc + "\"><code>" + f.name + "</code><br>(" + f.unit +
         ")</th>";
  }
  h += "</tr>";
  std::vector<double> drift;
  for (const RunView& v : views) {
    h += "<tr><td>" + Esc(v.name) + "</td>";
    for (const MetricField& f : Fields(v.run->metrics)) {
      h += "<td class=\"num\">" + Cell(f) + "</td>";
    }
    h += "</tr>";
    drift.push_back(v.run->metrics.drift_pct_final);
  }
  h += "</table></div>";
  const DriftSummary s = SummarizeDrift(drift);
  h += "<p>Final drift over " + std::to_string(s.runs) + " runs: mean <b>" +
       svg::FormatNumber(s.mean, 3) + " %</b>, median " + svg::FormatNumber(s.median, 3) +
       " %, worst " + svg::FormatNumber(s.worst, 3) + " %";
  if (s.non_finite > 0) h += " (" + std::to_string(s.non_finite) + " runs without a figure)";
  if (std::isfinite(o.reference_drift_pct)) {
    h += "; " + Esc(o.reference_label) + ": " + svg::FormatNumber(o.reference_drift_pct, 3) + " %";
  }
  return h + ".</p>";
}

const char* const kCss =
    "body{font-family:sans-serif;margin:16px 24px;color:#111;max-width:1300px}"
    "h1{font-size:22px;margin:0 0 8px}h2{font-size:17px;margin:22px 0 8px;"
    "border-bottom:1px solid #ccc}"
    "table{border-collapse:collapse;font-size:13px;margin:6px 0}"
    "td,th{border:1px solid #ccc;padding:3px 7px;text-align:left;vertical-align:top}"
    "th{background:#f2f2f2}td.num{text-align:right;font-variant-numeric:tabular-nums}"
    ".scroll{overflow-x:auto}.sw{display:inline-block;width:10px;height:10px;margin-right:5px}"
    "figure{margin:10px 0 18px}svg{display:block;max-width:100%;height:auto}"
    "pre{background:#f7f7f7;padding:8px;font-size:12px;overflow-x:auto}"
    ".verdict-ok{color:#006400}.verdict-bad{color:#B00000}";

}  // namespace

void ReportOptions::Validate(const std::string& where) const {
  if (!std::isnan(reference_drift_pct) &&
      !(std::isfinite(reference_drift_pct) && reference_drift_pct >= 0.0)) {
    throw InputError(where +
                     ".reference_drift_pct: must be NaN (none) or a finite value >= 0, got " +
                     svg::FormatNumber(reference_drift_pct));
  }
  if (max_points_per_series < 10) {
    throw InputError(where + ".max_points_per_series: must be >= 10, got " +
                     std::to_string(max_points_per_series));
  }
}

double PaperDriftPct(const std::string& scenario) {
  if (scenario == "straight_level") return 1.0;
  if (scenario == "straight_descending") return 1.5;
  if (scenario == "zigzag_level") return 2.5;
  if (scenario == "city_images") return 4.0;
  return kNaN;
}

std::string BuildReportHtml(const std::vector<RunRecord>& runs, const ReportOptions& options) {
  options.Validate("report");
  const std::vector<RunView> views = Prepare(runs);

  std::string h;
  h.reserve(1 << 20);
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" +
       Esc(options.title) + "</title><style>" + kCss + "</style></head><body>\n";
  h += "<h1>" + Esc(options.title) + "</h1>\n";
  if (views.empty()) h += "<p>No run was given.</p>";
  h += "<h2>Runs</h2>" + RunsTable(views) + "\n";
  if (views.size() == 1 && std::isfinite(options.reference_drift_pct)) {
    const double d = views[0].run->metrics.drift_pct_final;
    const bool ok = std::isfinite(d) && d < options.reference_drift_pct;
    h += std::string("<p class=\"") + (ok ? "verdict-ok" : "verdict-bad") + "\">Final drift " +
         svg::FormatNumber(d, 3) + " % against " + Esc(options.reference_label) + " " +
         svg::FormatNumber(options.reference_drift_pct, 3) +
         " %: " + (ok ? "below the reference" : "not below the reference") + ".</p>";
  }
  h += "<h2>Metrics</h2>" + MetricsTable(views, options) + "\n";

  h += "<h2>Plots</h2>\n";
  const auto figure = [&](const Figure& f) {
    h += "<figure>" + svg::RenderFigure(f) + "</figure>\n";
  };
  figure(TrajectoryFigure(views, options));
  figure(DistanceFigure(views, options));
  figure(AxisErrorFigure(
      views, options, "perr", "Position error with ±3σ", "position error", "m", 1.0, false,
      [](const ErrorSample& e) { return e.err_p_N; },
      [](const ErrorSample& e) { return e.sigma_p_N; }));
  figure(AxisErrorFigure(
      views, options, "verr", "Velocity error with ±3σ", "velocity error", "m/s", 1.0, false,
      [](const ErrorSample& e) { return e.err_v_N; },
      [](const ErrorSample& e) { return e.sigma_v_N; }));
  figure(AxisErrorFigure(
      views, options, "aerr", "Attitude error δθ (R_true = Exp(δθ) R̂) with ±3σ", "attitude error",
      "deg", kRadToDeg, true, [](const ErrorSample& e) { return e.err_theta_B; },
      [](const ErrorSample& e) { return e.sigma_theta_B; }));
  figure(ConsistencyFigure(views, options));
  figure(BiasFigure(views, options, false));
  figure(BiasFigure(views, options, true));
  const bool integrity = std::any_of(views.begin(), views.end(),
                                     [](const RunView& v) { return !v.run->integrity.empty(); });
  if (integrity) figure(IntegrityFigure(views, options));

  h += "<h2>Configuration</h2>\n";
  for (const RunView& v : views) {
    h += "<details><summary>Resolved configuration: " + Esc(v.name) + "</summary><pre>" +
         (v.run->resolved_config_yaml.empty() ? std::string("(not recorded)")
                                              : Esc(v.run->resolved_config_yaml)) +
         "</pre></details>\n";
  }
  h += "</body></html>\n";
  return h;
}

}  // namespace vigil
