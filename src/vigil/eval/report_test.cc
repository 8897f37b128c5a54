#include "vigil/eval/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <regex>

#include "vigil/core/error.h"
#include "vigil/core/so3.h"
#include "vigil/eval/metrics.h"
#include "vigil/eval/svg_plot.h"

namespace vigil {
namespace {

/// A plausible run: 25 m/s north with a gentle weave, GPS (5 Hz) until `gps_until_s` with a few
/// rejected fixes, then an estimate whose error and covariance grow. Truth at 100 Hz, estimate at
/// 20 Hz. `error_gain` scales the drift so that overlaid runs differ.
RunRecord SyntheticRun(double duration_s, const std::string& label, double error_gain = 1.0,
                       double gps_until_s = 30.0) {
  RunRecord r;
  r.label = label;
  r.scenario = "straight_level";
  r.seed = 7;
  r.resolved_config_yaml = "scenario: straight_level\nimu:\n  rate_hz: 200\n";
  const auto truth_at = [](double t) {
    TruthSample s;
    s.t_ns = FromSeconds(t);
    s.p_NB = Eigen::Vector3d(25.0 * t, 30.0 * std::sin(0.02 * t), -150.0);
    s.v_N = Eigen::Vector3d(25.0, 0.6 * std::cos(0.02 * t), 0.0);
    s.q_BN = ExpQ(Eigen::Vector3d(0.0, 0.0, -0.024 * std::cos(0.02 * t)));
    s.beta_a = Eigen::Vector3d(0.5, -0.4, 0.4);
    s.beta_w = Eigen::Vector3d(0.04, -0.05, -0.05);
    return s;
  };
  const int n_truth = static_cast<int>(duration_s * 100.0);
  r.truth.reserve(n_truth + 1);
  for (int k = 0; k <= n_truth; ++k) r.truth.push_back(truth_at(k * 0.01));
  const int n_est = static_cast<int>(duration_s * 20.0);
  r.estimate.reserve(n_est + 1);
  for (int k = 0; k <= n_est; ++k) {
    const double t = k * 0.05;
    const TruthSample s = truth_at(t);
    const double since_loss = std::max(0.0, t - gps_until_s);
    const double sigma_p = 0.3 + error_gain * 0.004 * since_loss;
    EstimateSample e;
    e.t_ns = s.t_ns;
    e.p_NB = s.p_NB + Eigen::Vector3d(sigma_p * std::sin(0.3 * t),
                                      0.7 * sigma_p * std::cos(0.2 * t), 0.2 * std::sin(0.5 * t));
    e.v_N = s.v_N + Eigen::Vector3d(0.05 * std::sin(0.4 * t), 0.04 * std::cos(0.3 * t), 0.01);
    const Eigen::Vector3d dtheta(0.001 * std::sin(0.1 * t), -0.0008, 0.002 * std::cos(0.05 * t));
    e.q_BN = ExpQ(-dtheta) * s.q_BN;
    const double converge = 1.0 - std::exp(-t / 10.0);
    e.beta_a = s.beta_a * converge + Eigen::Vector3d(0.01, -0.02, 0.005) * std::sin(0.1 * t);
    e.beta_w = s.beta_w * converge;
    e.P_p = Eigen::Vector3d(sigma_p * sigma_p, sigma_p * sigma_p, 0.25).asDiagonal();
    e.P_v_N = Eigen::Matrix3d::Identity() * 0.0025;
    e.P_theta = Eigen::Matrix3d::Identity() * 4e-6;
    e.sigma_beta_a = Eigen::Vector3d::Constant(0.5 * std::exp(-t / 20.0) + 0.01);
    e.sigma_beta_w = Eigen::Vector3d::Constant(0.05 * std::exp(-t / 20.0) + 0.001);
    r.estimate.push_back(e);
  }
  for (int k = 0; k * 0.2 < std::min(gps_until_s, duration_s); ++k) {
    UpdateReport u;
    u.t_ns = FromSeconds(k * 0.2);
    u.kind = MeasurementKind::kGpsPosition;
    u.dof = 3;
    u.nis = 1.0 + 2.0 * std::fabs(std::sin(1.7 * k));
    u.accepted = k % 37 != 5;
    if (!u.accepted) u.nis = 40.0 + k;
    u.gate = 16.27;
    r.updates.push_back(u);
  }
  const double loss = gps_until_s < duration_s ? gps_until_s : std::nan("");
  r.metrics = ComputeMetrics(r.truth, r.estimate, r.updates, r.g_N, loss);
  r.errors = ComputeErrors(r.truth, r.estimate, r.g_N);
  return r;
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

/// Concatenation of every <svg …</svg> part of the page.
std::string SvgParts(const std::string& html) {
  std::string out;
  for (std::size_t p = html.find("<svg"); p != std::string::npos; p = html.find("<svg", p + 1)) {
    const std::size_t end = html.find("</svg>", p);
    if (end == std::string::npos) break;
    out += html.substr(p, end - p);
  }
  return out;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

constexpr std::size_t kFigures = 8;  // trajectory, distance, p/v/θ errors, NEES/NIS, 2 biases

TEST(Report, HasOneSvgPerFigureWithUnitsOnTheAxes) {
  ReportOptions o;
  o.reference_drift_pct = PaperDriftPct("straight_level");
  const std::string html = BuildReportHtml({SyntheticRun(120.0, "known landmarks")}, o);
  EXPECT_EQ(Count(html, "<svg"), kFigures);
  EXPECT_EQ(Count(html, "</svg>"), kFigures);
  for (const char* label :
       {"east (m)", "north (m)", "distance flown (m)", "e2d (m)", "drift (%)", "time (s)",
        "position error (m)", "velocity error (m/s)", "attitude error (deg)", "NEES (–)", "NIS (–)",
        "β_a (m/s²)", "β_ω (deg/s)"}) {
    const std::string text = std::string(">").append(label).append("</text>");
    EXPECT_NE(html.find(text), std::string::npos) << label;
  }
  EXPECT_NE(html.find("paper: 1 %"), std::string::npos);         // reference line legend
  EXPECT_NE(html.find("χ²(3) 95 % bounds"), std::string::npos);  // consistency bounds
  EXPECT_NE(html.find("GPS fix rejected"), std::string::npos);
  EXPECT_NE(html.find("GPS lost (t = 30 s)"), std::string::npos);
}

TEST(Report, ZUpWorldLabelsTrajectoryAxesXY) {
  RunRecord r = SyntheticRun(40.0, "euroc-like");
  r.g_N = Eigen::Vector3d(0.0, 0.0, -9.81);
  r.errors.clear();  // recomputed from truth and estimate with the record's g_N
  const std::string html = BuildReportHtml({r}, ReportOptions{});
  EXPECT_NE(html.find(">x (m)</text>"), std::string::npos);
  EXPECT_NE(html.find(">y (m)</text>"), std::string::npos);
  EXPECT_EQ(html.find("north (m)"), std::string::npos);
}

TEST(Report, TablesListEveryMetricWithItsUnit) {
  const std::string html = BuildReportHtml({SyntheticRun(60.0, "one")}, ReportOptions{});
  for (const char* field :
       {"flight_s", "distance_m", "gps_loss_t_s", "drift_pct_final", "drift_pct_from_gps_loss",
        "e2d_final_m", "e2d_max_m", "e3d_final_m", "ate_m", "rpe_100m_m", "nees_pos_mean",
        "nees_att_mean", "nis_gps_mean", "gps_fixes_accepted", "gps_fixes_rejected", "wall_s",
        "realtime_factor"}) {
    EXPECT_NE(html.find("<code>" + std::string(field) + "</code>"), std::string::npos) << field;
  }
  EXPECT_NE(html.find("<td>7</td>"), std::string::npos);  // the seed
}

TEST(Report, OverlaysRunsWithALegendEntryPerRun) {
  const std::vector<RunRecord> runs{SyntheticRun(60.0, "msckf <A>", 1.0),
                                    SyntheticRun(60.0, "paper mode", 3.0)};
  const std::string html = BuildReportHtml(runs, ReportOptions{});
  EXPECT_EQ(Count(html, "<svg"), kFigures);
  EXPECT_NE(html.find(">estimate: msckf &lt;A&gt;</text>"), std::string::npos);
  EXPECT_NE(html.find(">estimate: paper mode</text>"), std::string::npos);
  EXPECT_NE(html.find(">paper mode</text>"), std::string::npos);  // error plots' legend
  EXPECT_EQ(html.find("msckf <A>"), std::string::npos);           // always escaped
  // The summary table has one row per run.
  EXPECT_NE(html.find("<tr><td>msckf &lt;A&gt;</td>"), std::string::npos);
  EXPECT_NE(html.find("<tr><td>paper mode</td>"), std::string::npos);
}

TEST(Report, ManySeedsCollapseIntoABandWithMedian) {
  std::vector<RunRecord> runs;
  for (int k = 1; k <= 20; ++k) {
    runs.push_back(SyntheticRun(60.0, "seed " + std::to_string(k), 0.5 + 0.1 * k));
  }
  ReportOptions o;
  o.band = true;
  o.reference_drift_pct = 1.0;
  const std::string html = BuildReportHtml(runs, o);
  EXPECT_EQ(Count(html, "<svg"), kFigures);
  EXPECT_NE(html.find("min–max of 20 runs"), std::string::npos);
  EXPECT_NE(html.find("median of 20 runs"), std::string::npos);
  EXPECT_NE(html.find("Final drift over 20 runs"), std::string::npos);
}

TEST(Report, IsSelfContainedWithoutScriptOrNetwork) {
  const std::string html = BuildReportHtml({SyntheticRun(60.0, "x")}, ReportOptions{});
  const std::string lower = Lower(html);
  for (const char* bad : {"http", "<script", "<link", "<img", "@import", "javascript:", "src="}) {
    EXPECT_EQ(lower.find(bad), std::string::npos) << bad;
  }
}

TEST(Report, EscapesTheConfigurationText) {
  RunRecord r = SyntheticRun(20.0, "x");
  r.resolved_config_yaml = "note: a < b && c > d\nname: \"<script>\"\n";
  const std::string html = BuildReportHtml({r}, ReportOptions{});
  EXPECT_NE(html.find("note: a &lt; b &amp;&amp; c &gt; d"), std::string::npos);
  EXPECT_EQ(html.find("a < b"), std::string::npos);
  EXPECT_EQ(Lower(html).find("<script"), std::string::npos);
  EXPECT_NE(html.find("<details>"), std::string::npos);
}

TEST(Report, DecimatesEveryLineToTheBound) {
  ReportOptions o;
  o.max_points_per_series = 300;
  const std::string html = BuildReportHtml({SyntheticRun(600.0, "long")}, o);  // 12k estimates
  // Line paths are the only ones with stroke-linejoin; each point carries exactly one comma.
  const std::regex line_path("<path d=\"([^\"]*)\"[^>]*stroke-linejoin");
  std::size_t lines = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), line_path);
       it != std::sregex_iterator(); ++it) {
    ++lines;
    EXPECT_LE(Count((*it)[1].str(), ","), 300u);
  }
  EXPECT_GT(lines, 20u);
}

TEST(Report, EmptyInputsStillGiveAValidPageWithoutNaNCoordinates) {
  RunRecord no_truth = SyntheticRun(30.0, "no truth");
  no_truth.truth.clear();
  no_truth.errors.clear();
  no_truth.updates.clear();
  no_truth.metrics = ComputeMetrics(no_truth.truth, no_truth.estimate, no_truth.updates,
                                    no_truth.g_N, std::nan(""));
  RunRecord no_updates = SyntheticRun(30.0, "no updates");
  no_updates.updates.clear();
  RunRecord nothing;
  nothing.metrics = ComputeMetrics({}, {}, {}, nothing.g_N, std::nan(""));
  RunRecord no_covariance = SyntheticRun(30.0, "tum file");
  for (auto& e : no_covariance.estimate) e.has_covariance = false;
  no_covariance.errors.clear();

  for (const std::vector<RunRecord>& runs :
       {std::vector<RunRecord>{no_truth}, std::vector<RunRecord>{no_updates},
        std::vector<RunRecord>{nothing}, std::vector<RunRecord>{no_covariance},
        std::vector<RunRecord>{}, std::vector<RunRecord>{no_truth, nothing, no_updates}}) {
    const std::string html = BuildReportHtml(runs, ReportOptions{});
    EXPECT_EQ(Count(html, "<svg"), kFigures);
    EXPECT_EQ(html.rfind("</html>\n"), html.size() - 8);
    const std::string svg = Lower(SvgParts(html));
    EXPECT_EQ(svg.find("nan"), std::string::npos);
    EXPECT_EQ(svg.find("inf"), std::string::npos);
  }
  const std::string html = BuildReportHtml({no_truth}, ReportOptions{});
  EXPECT_NE(html.find("no truth: no error"), std::string::npos);
  EXPECT_NE(html.find("no GPS position update"), std::string::npos);
}

TEST(Report, OneHourFlightStaysUnderFiveMegabytes) {
  std::vector<RunRecord> runs;
  runs.push_back(SyntheticRun(3600.0, "one hour"));  // 72k estimates, 360k truth samples
  ASSERT_EQ(runs[0].estimate.size(), 72001u);
  // Size only: the time to build it is a speed figure, for a benchmark, not for a test.
  const std::string html = BuildReportHtml(runs, ReportOptions{});
  EXPECT_LT(html.size(), 5u * 1000u * 1000u);
}

TEST(Report, ValidateNamesTheBadField) {
  ReportOptions o;
  o.max_points_per_series = 3;
  try {
    BuildReportHtml({}, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("report.max_points_per_series"), std::string::npos);
  }
  o = ReportOptions{};
  o.reference_drift_pct = -1.0;
  EXPECT_THROW(o.Validate("report"), InputError);
}

TEST(Report, PaperDriftFigures) {
  EXPECT_DOUBLE_EQ(PaperDriftPct("straight_level"), 1.0);
  EXPECT_DOUBLE_EQ(PaperDriftPct("straight_descending"), 1.5);
  EXPECT_DOUBLE_EQ(PaperDriftPct("zigzag_level"), 2.5);
  EXPECT_TRUE(std::isnan(PaperDriftPct("from_file")));
}

TEST(SvgPlot, NiceTicksCoverTheRangeWithRoundSteps) {
  const auto t = svg::NiceTicks(0.0, 3000.0, 5);
  ASSERT_GE(t.size(), 2u);
  EXPECT_DOUBLE_EQ(t.front(), 0.0);
  EXPECT_DOUBLE_EQ(t.back(), 3000.0);
  EXPECT_DOUBLE_EQ(t[1] - t[0], 500.0);
  const auto u = svg::NiceTicks(-0.13, 0.42, 5);
  EXPECT_LE(u.front(), -0.13);
  EXPECT_GE(u.back(), 0.42);
  EXPECT_NEAR(u[1] - u[0], 0.1, 1e-12);
}

TEST(SvgPlot, NumbersAreCompact) {
  EXPECT_EQ(svg::FormatNumber(0.0123456), "0.01235");
  EXPECT_EQ(svg::FormatNumber(1.5e6), "1.5e6");
  EXPECT_EQ(svg::FormatNumber(2e-5), "2e-5");
  EXPECT_EQ(svg::FormatNumber(std::nan("")), "n/a");
  EXPECT_EQ(svg::FormatTick(0.25, 0.05), "0.25");
  EXPECT_EQ(svg::FormatTick(1500.0, 500.0), "1500");
  EXPECT_EQ(svg::FormatTick(-1e-17, 0.1), "0.0");
  EXPECT_EQ(svg::EscapeXml("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
}

TEST(SvgPlot, DecimationKeepsTheBoundAndTheExtremes) {
  std::vector<double> x(100000), y(100000);
  for (std::size_t i = 0; i < x.size(); ++i) {
    x[i] = static_cast<double>(i);
    y[i] = std::sin(0.001 * i);
  }
  y[54321] = 50.0;  // a spike must survive
  y[77777] = -40.0;
  y[1000] = std::nan("");  // and so must a gap
  svg::Series s;
  s.x = x;
  s.y = y;
  svg::Decimate(s, 1000);
  EXPECT_LE(s.x.size(), 1000u);
  EXPECT_GT(s.x.size(), 500u);
  EXPECT_DOUBLE_EQ(s.x.front(), 0.0);
  EXPECT_DOUBLE_EQ(s.x.back(), 99999.0);
  EXPECT_NE(std::find(s.y.begin(), s.y.end(), 50.0), s.y.end());
  EXPECT_NE(std::find(s.y.begin(), s.y.end(), -40.0), s.y.end());
  EXPECT_TRUE(std::any_of(s.y.begin(), s.y.end(), [](double v) { return std::isnan(v); }));
  EXPECT_TRUE(std::is_sorted(s.x.begin(), s.x.end()));
}

TEST(SvgPlot, FigureHasLegendAndClipsToTheOverride) {
  svg::Figure f;
  f.id = "t";
  f.title = "test";
  svg::Panel p;
  p.x_label = "time (s)";
  p.y_label = "value (m)";
  p.y_max = 2.0;
  svg::Series s;
  s.name = "line";
  s.x = {0, 1, 2};
  s.y = {0, 1, 100};
  s.style.marker = svg::Marker::kSquare;
  p.series.push_back(s);
  f.panels.push_back(p);
  const std::string out = svg::RenderFigure(f);
  EXPECT_EQ(out.rfind("<svg", 0), 0u);
  EXPECT_NE(out.find(">line</text>"), std::string::npos);
  EXPECT_NE(out.find("clip-path=\"url(#t-c0)\""), std::string::npos);
  EXPECT_NE(out.find(">2.0</text>"), std::string::npos);  // top tick at the override
  EXPECT_EQ(out.find(">100</text>"), std::string::npos);  // not stretched to the outlier
}

}  // namespace
}  // namespace vigil
