#include "vigil/eval/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace vigil::svg {
namespace {

// Panel margins, px: room for tick labels and axis labels.
constexpr double kLeft = 60.0;
constexpr double kRight = 14.0;
constexpr double kTop = 24.0;
constexpr double kBottom = 42.0;
constexpr double kTitleHeight = 24.0;
constexpr double kLegendRow = 18.0;
constexpr double kCharWidth = 5.9;  // average advance of an 11 px sans-serif glyph
constexpr double kMaxPixel = 1e5;   // far-off points are clamped (they lie outside the clip)

void AppendNumber(std::string& out, double v) {
  v = std::clamp(v, -kMaxPixel, kMaxPixel);
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.1f", v);
  int len = n;
  if (len >= 2 && buf[len - 1] == '0' && buf[len - 2] == '.') len -= 2;
  if (len == 2 && buf[0] == '-' && buf[1] == '0') {
    out += '0';
    return;
  }
  out.append(buf, static_cast<std::size_t>(len));
}

std::string Num(double v) {
  std::string s;
  AppendNumber(s, v);
  return s;
}

std::size_t Utf8Length(const std::string& s) {
  std::size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

bool Finite(double v) { return std::isfinite(v); }

/// One axis: data range, ticks and the mapping to pixels.
struct Axis {
  double lo = 0.0, hi = 1.0;  // in axis units (log10 of the value on a log axis)
  bool log = false;
  std::vector<double> ticks;  // in axis units
  double step = 1.0;          // tick step, in axis units
  double pixel_lo = 0.0, pixel_hi = 1.0;

  double Unit(double v) const { return log ? std::log10(v) : v; }
  bool Drawable(double v) const { return Finite(v) && (!log || v > 0.0); }
  double Pixel(double v) const {
    return pixel_lo + (Unit(v) - lo) / (hi - lo) * (pixel_hi - pixel_lo);
  }
};

struct Extent {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void Add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool Empty() const { return !(lo <= hi); }
};

/// `tight`: the axis spans exactly the data (ticks inside it); otherwise it extends to the nice
/// ticks around the data.
Axis MakeAxis(Extent e, std::optional<double> lo_override, std::optional<double> hi_override,
              bool log, bool tight) {
  Axis a;
  a.log = log;
  if (lo_override && (!log || *lo_override > 0.0)) e.lo = *lo_override;
  if (hi_override && (!log || *hi_override > 0.0)) e.hi = *hi_override;
  if (e.Empty()) {
    e.lo = log ? 1.0 : 0.0;
    e.hi = log ? 10.0 : 1.0;
  }
  if (log) {
    double lo = std::floor(std::log10(e.lo));
    double hi = std::ceil(std::log10(e.hi));
    if (hi <= lo) hi = lo + 1.0;
    const double step = std::max(1.0, std::ceil((hi - lo) / 6.0));
    a.lo = lo;
    a.hi = lo + std::ceil((hi - lo) / step) * step;
    a.step = step;
    const long n = std::lround((a.hi - a.lo) / step);
    for (long i = 0; i <= n; ++i) a.ticks.push_back(a.lo + static_cast<double>(i) * step);
    return a;
  }
  if (e.hi - e.lo <= 0.0) {
    const double pad = std::max(1e-9, std::abs(e.lo) * 0.1);
    e.lo -= pad;
    e.hi += pad;
  }
  if (!tight) {  // a little room, so that a line at the extreme does not sit on the frame
    const double pad = 0.02 * (e.hi - e.lo);
    if (!lo_override) e.lo -= pad;
    if (!hi_override) e.hi += pad;
  }
  a.ticks = NiceTicks(e.lo, e.hi, 5);
  a.step = a.ticks.size() > 1 ? a.ticks[1] - a.ticks[0] : 1.0;
  if (!tight) {
    a.lo = a.ticks.front();
    a.hi = a.ticks.back();
    return a;
  }
  a.lo = e.lo;
  a.hi = e.hi;
  const double eps = 1e-9 * a.step;
  std::erase_if(a.ticks, [&](double t) { return t < a.lo - eps || t > a.hi + eps; });
  return a;
}

/// Sub-path of one marker centred at (x, y) in pixels.
void AppendMarker(std::string& d, Marker m, double x, double y, double r) {
  auto move = [&](double px, double py) {
    d += 'M';
    AppendNumber(d, px);
    d += ',';
    AppendNumber(d, py);
  };
  auto rel = [&](char c, double dx, double dy) {
    d += c;
    AppendNumber(d, dx);
    d += ',';
    AppendNumber(d, dy);
  };
  switch (m) {
    case Marker::kNone:
      return;
    case Marker::kCircle:
      move(x - r, y);
      d += "a" + Num(r) + "," + Num(r) + " 0 1,0 " + Num(2 * r) + ",0a" + Num(r) + "," + Num(r) +
           " 0 1,0 " + Num(-2 * r) + ",0z";
      return;
    case Marker::kSquare:
      move(x - 0.85 * r, y - 0.85 * r);
      d += "h" + Num(1.7 * r) + "v" + Num(1.7 * r) + "h" + Num(-1.7 * r) + "z";
      return;
    case Marker::kTriangle:
      move(x, y - 1.1 * r);
      rel('l', r, 1.8 * r);
      rel('l', -2 * r, 0);
      d += 'z';
      return;
    case Marker::kDiamond:
      move(x, y - 1.2 * r);
      rel('l', r, 1.2 * r);
      rel('l', -r, 1.2 * r);
      rel('l', -r, -1.2 * r);
      d += 'z';
      return;
    case Marker::kCross:
      move(x - r, y - r);
      rel('l', 2 * r, 2 * r);
      rel('m', 0, -2 * r);
      rel('l', -2 * r, 2 * r);
      return;
    case Marker::kPlus:
      move(x - 1.2 * r, y);
      d += "h" + Num(2.4 * r);
      rel('m', -1.2 * r, -1.2 * r);
      d += "v" + Num(2.4 * r);
      return;
  }
}

bool StrokedMarker(Marker m) { return m == Marker::kCross || m == Marker::kPlus; }

std::string MarkerElement(const std::string& d, const Style& s) {
  if (d.empty()) return {};
  if (StrokedMarker(s.marker)) {
    return "<path d=\"" + d + "\" fill=\"none\" stroke=\"" + s.color + "\" stroke-width=\"1.6\"/>";
  }
  return "<path d=\"" + d + "\" fill=\"" + s.color + "\" stroke=\"#fff\" stroke-width=\"0.6\"/>";
}

std::string StrokeAttributes(const Style& s) {
  std::string a = " fill=\"none\" stroke=\"" + s.color + "\" stroke-width=\"" + Num(s.width) + "\"";
  if (!s.dash.empty()) a += " stroke-dasharray=\"" + s.dash + "\"";
  return a;
}

struct LegendItem {
  enum Kind { kLine, kBand } kind = kLine;
  std::string name;
  Style style;
  bool draw_line = true;
  std::string fill;
  double opacity = 0.2;
};

std::string LegendSwatch(const LegendItem& item, double x, double y) {
  std::string s;
  if (item.kind == LegendItem::kBand) {
    s += "<rect x=\"" + Num(x) + "\" y=\"" + Num(y - 5) + "\" width=\"26\" height=\"10\" fill=\"" +
         item.fill + "\" fill-opacity=\"" + Num(std::max(item.opacity, 0.25)) + "\"/>";
    return s;
  }
  if (item.draw_line) {
    s += "<path d=\"M" + Num(x) + "," + Num(y) + "h26\"" + StrokeAttributes(item.style) + "/>";
  }
  std::string d;
  AppendMarker(d, item.style.marker, x + 13, y, std::min(item.style.marker_size, 4.0));
  s += MarkerElement(d, item.style);
  return s;
}

class PanelRenderer {
 public:
  PanelRenderer(const Panel& panel, double x0, double y0, double w, double h, std::string clip_id)
      : p_(panel), x0_(x0), y0_(y0), w_(w), h_(h), clip_id_(std::move(clip_id)) {}

  std::string Render() {
    Extent ex, ey;
    const auto add_x = [&](double v) {
      if (Finite(v)) ex.Add(v);
    };
    const auto add_y = [&](double v) {
      if (Finite(v) && (!p_.log_y || v > 0.0)) ey.Add(v);
    };
    bool has_data = false;
    for (const Series& s : p_.series) {
      for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (!Finite(s.x[i]) || !Finite(s.y[i]) || (p_.log_y && s.y[i] <= 0.0)) continue;
        add_x(s.x[i]);
        add_y(s.y[i]);
        has_data = true;
      }
    }
    for (const Band& b : p_.bands) {
      for (std::size_t i = 0; i < b.x.size() && i < b.lo.size() && i < b.hi.size(); ++i) {
        if (!Finite(b.x[i]) || !Finite(b.lo[i]) || !Finite(b.hi[i])) continue;
        add_x(b.x[i]);
        add_y(b.lo[i]);
        add_y(b.hi[i]);
        has_data = true;
      }
    }
    if (has_data) {
      for (const RefLine& l : p_.lines) {
        if (l.horizontal) {
          add_y(l.value);
        } else {
          add_x(l.value);
        }
      }
    }
    x_ = MakeAxis(ex, p_.x_min, p_.x_max, false, true);
    y_ = MakeAxis(ey, p_.y_min, p_.y_max, p_.log_y, false);
    x_.pixel_lo = x0_ + kLeft;
    x_.pixel_hi = x0_ + w_ - kRight;
    y_.pixel_lo = y0_ + h_ - kBottom;
    y_.pixel_hi = y0_ + kTop;

    std::string out;
    const double px = x_.pixel_lo, py = y_.pixel_hi;
    const double pw = x_.pixel_hi - x_.pixel_lo, ph = y_.pixel_lo - y_.pixel_hi;
    out += "<text x=\"" + Num(px + pw / 2) + "\" y=\"" + Num(y0_ + 15) +
           "\" text-anchor=\"middle\" font-weight=\"bold\">" + EscapeXml(p_.title) + "</text>";
    // Axis labels.
    out += "<text x=\"" + Num(px + pw / 2) + "\" y=\"" + Num(y0_ + h_ - 6) +
           "\" text-anchor=\"middle\">" + EscapeXml(p_.x_label) + "</text>";
    const double ylx = x0_ + 13, yly = py + ph / 2;
    out += "<text x=\"" + Num(ylx) + "\" y=\"" + Num(yly) +
           "\" text-anchor=\"middle\" transform=\"rotate(-90 " + Num(ylx) + " " + Num(yly) +
           ")\">" + EscapeXml(p_.y_label) + "</text>";
    out += "<rect x=\"" + Num(px) + "\" y=\"" + Num(py) + "\" width=\"" + Num(pw) + "\" height=\"" +
           Num(ph) + "\" fill=\"#fff\" stroke=\"#444\"/>";
    if (!has_data) {
      out += "<text x=\"" + Num(px + pw / 2) + "\" y=\"" + Num(py + ph / 2) +
             "\" text-anchor=\"middle\" fill=\"#777\">" + EscapeXml(p_.empty_note) + "</text>";
      return out;
    }
    out += Ticks();
    out += "<clipPath id=\"" + clip_id_ + "\"><rect x=\"" + Num(px) + "\" y=\"" + Num(py) +
           "\" width=\"" + Num(pw) + "\" height=\"" + Num(ph) + "\"/></clipPath>";
    out += "<g clip-path=\"url(#" + clip_id_ + ")\">";
    for (const Band& b : p_.bands) out += BandPath(b);
    for (const RefLine& l : p_.lines) out += Line(l);
    for (const Series& s : p_.series) out += SeriesPaths(s);
    out += "</g>";
    return out;
  }

 private:
  std::string Ticks() const {
    std::string grid, labels;
    const auto tick_text = [&](const Axis& a, double t) {
      if (a.log) {
        const int k = static_cast<int>(std::lround(t));
        if (k >= -4 && k <= 5) return FormatNumber(std::pow(10.0, k), 4);
        return "1e" + std::to_string(k);
      }
      return FormatTick(t, a.step);
    };
    for (double t : x_.ticks) {
      const double X = x_.pixel_lo + (t - x_.lo) / (x_.hi - x_.lo) * (x_.pixel_hi - x_.pixel_lo);
      grid.append("M").append(Num(X)).append(",").append(Num(y_.pixel_hi));
      grid.append("V").append(Num(y_.pixel_lo));
      labels += "<text x=\"" + Num(X) + "\" y=\"" + Num(y_.pixel_lo + 14) +
                "\" text-anchor=\"middle\">" + tick_text(x_, t) + "</text>";
    }
    for (double t : y_.ticks) {
      const double Y = y_.pixel_lo + (t - y_.lo) / (y_.hi - y_.lo) * (y_.pixel_hi - y_.pixel_lo);
      grid.append("M").append(Num(x_.pixel_lo)).append(",").append(Num(Y));
      grid.append("H").append(Num(x_.pixel_hi));
      labels += "<text x=\"" + Num(x_.pixel_lo - 5) + "\" y=\"" + Num(Y + 4) +
                "\" text-anchor=\"end\">" + tick_text(y_, t) + "</text>";
    }
    return "<path d=\"" + grid + "\" stroke=\"#e2e2e2\" fill=\"none\"/>" + labels;
  }

  std::string BandPath(const Band& b) const {
    std::string d;
    const std::size_t n = std::min({b.x.size(), b.lo.size(), b.hi.size()});
    std::size_t i = 0;
    while (i < n) {
      const auto ok = [&](std::size_t k) {
        return Finite(b.x[k]) && y_.Drawable(b.lo[k]) && y_.Drawable(b.hi[k]);
      };
      while (i < n && !ok(i)) ++i;
      std::size_t j = i;
      while (j < n && ok(j)) ++j;
      if (j > i) {
        for (std::size_t k = i; k < j; ++k) {
          d += k == i ? 'M' : 'L';
          AppendNumber(d, x_.Pixel(b.x[k]));
          d += ',';
          AppendNumber(d, y_.Pixel(b.hi[k]));
        }
        for (std::size_t k = j; k-- > i;) {
          d += 'L';
          AppendNumber(d, x_.Pixel(b.x[k]));
          d += ',';
          AppendNumber(d, y_.Pixel(b.lo[k]));
        }
        d += 'z';
      }
      i = j;
    }
    if (d.empty()) return {};
    return "<path d=\"" + d + "\" fill=\"" + b.color + "\" fill-opacity=\"" + Num(b.opacity) +
           "\" stroke=\"none\"/>";
  }

  std::string Line(const RefLine& l) const {
    const Axis& a = l.horizontal ? y_ : x_;
    if (!a.Drawable(l.value)) return {};
    std::string d;
    if (l.horizontal) {
      d = "M" + Num(x_.pixel_lo) + "," + Num(y_.Pixel(l.value)) + "H" + Num(x_.pixel_hi);
    } else {
      d = "M" + Num(x_.Pixel(l.value)) + "," + Num(y_.pixel_hi) + "V" + Num(y_.pixel_lo);
    }
    return "<path d=\"" + d + "\"" + StrokeAttributes(l.style) + "/>";
  }

  std::string SeriesPaths(const Series& s) const {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    std::vector<std::size_t> drawn;  // indices of drawable points
    std::string d;
    bool pen_down = false;
    double last_x = 0.0, last_y = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!Finite(s.x[i]) || !y_.Drawable(s.y[i])) {
        pen_down = false;
        continue;
      }
      drawn.push_back(i);
      if (!s.draw_line) continue;
      const double X = std::round(x_.Pixel(s.x[i]) * 10.0) / 10.0;
      const double Y = std::round(y_.Pixel(s.y[i]) * 10.0) / 10.0;
      if (pen_down && X == last_x && Y == last_y) continue;
      d += pen_down ? ' ' : 'M';
      AppendNumber(d, X);
      d += ',';
      AppendNumber(d, Y);
      if (!pen_down) d += 'L';
      pen_down = true;
      last_x = X;
      last_y = Y;
    }
    std::string out;
    if (s.draw_line && !d.empty()) {
      // Each sub-path is "Mx,yL x,y x,y…"; a lone point leaves a dangling 'L' that is dropped.
      std::string clean;
      clean.reserve(d.size());
      for (std::size_t k = 0; k < d.size(); ++k) {
        if (d[k] == 'L' && (k + 1 == d.size() || d[k + 1] == 'M')) continue;
        clean += d[k];
      }
      out +=
          "<path d=\"" + clean + "\"" + StrokeAttributes(s.style) + " stroke-linejoin=\"round\"/>";
    }
    if (s.style.marker != Marker::kNone && !drawn.empty()) {
      std::string md;
      if (!s.draw_line) {
        for (std::size_t i : drawn) {
          AppendMarker(md, s.style.marker, x_.Pixel(s.x[i]), y_.Pixel(s.y[i]), s.style.marker_size);
        }
      } else {
        const int count = std::max(1, s.style.marker_count);
        std::size_t previous = drawn.size();
        for (int j = 0; j < count; ++j) {
          const double f = (j + 0.5 + s.style.marker_phase) / count;
          const std::size_t k =
              std::min(drawn.size() - 1, static_cast<std::size_t>(f * drawn.size()) % drawn.size());
          if (k == previous) continue;
          previous = k;
          const std::size_t i = drawn[k];
          AppendMarker(md, s.style.marker, x_.Pixel(s.x[i]), y_.Pixel(s.y[i]), s.style.marker_size);
        }
      }
      out += MarkerElement(md, s.style);
    }
    return out;
  }

  const Panel& p_;
  double x0_, y0_, w_, h_;
  std::string clip_id_;
  Axis x_, y_;
};

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (!Finite(lo) || !Finite(hi)) return {0.0, 1.0};
  if (hi < lo) std::swap(lo, hi);
  if (hi == lo) {
    lo -= 0.5;
    hi += 0.5;
  }
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double r = raw / mag;
  const double step = (r < 1.5 ? 1.0 : r < 3.0 ? 2.0 : r < 7.0 ? 5.0 : 10.0) * mag;
  const double first = std::floor(lo / step + 1e-9);
  const double last = std::ceil(hi / step - 1e-9);
  std::vector<double> ticks;
  for (long i = 0; i <= std::lround(last - first); ++i) {
    const double t = (first + static_cast<double>(i)) * step;
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  }
  if (ticks.size() < 2) ticks.push_back(ticks.back() + step);
  return ticks;
}

std::string FormatTick(double value, double step) {
  if (!Finite(value)) return FormatNumber(value);
  const double a = std::max(std::abs(value), std::abs(step));
  if (a >= 1e6 || (a > 0.0 && a < 1e-4)) return FormatNumber(value, 3);
  const int decimals =
      step > 0.0 ? std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9))) : 0;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  std::string s(buf);
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);  // "-0.0"
  return s;
}

std::string FormatNumber(double value, int significant) {
  if (std::isnan(value)) return "n/a";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", std::max(1, significant), value);
  std::string s(buf);
  // "1.5e+06" -> "1.5e6", "2e-05" -> "2e-5".
  const std::size_t e = s.find('e');
  if (e != std::string::npos) {
    std::string mant = s.substr(0, e);
    std::string exp = s.substr(e + 1);
    const bool neg = exp[0] == '-';
    exp.erase(0, 1);
    exp.erase(0, std::min(exp.find_first_not_of('0'), exp.size() - 1));
    s = mant + "e" + (neg ? "-" : "") + exp;
  }
  return s;
}

std::string EscapeXml(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::vector<std::size_t> DecimateIndices(std::size_t n, std::size_t max_points,
                                         const std::vector<const std::vector<double>*>& channels) {
  std::vector<std::size_t> keep;
  if (n <= max_points || max_points < 3) {
    const std::size_t m = n <= max_points ? n : std::min(n, max_points);
    if (m == n) {
      keep.resize(n);
      for (std::size_t i = 0; i < n; ++i) keep[i] = i;
      return keep;
    }
    for (std::size_t k = 0; k < m; ++k) keep.push_back(m == 1 ? 0 : k * (n - 1) / (m - 1));
    return keep;
  }
  // Per bucket: min and max of each channel plus one non-finite sample (to keep line breaks).
  const std::size_t per_bucket = 2 * std::max<std::size_t>(1, channels.size()) + 1;
  const std::size_t buckets = std::max<std::size_t>(1, (max_points - 2) / per_bucket);
  const std::size_t inner = n - 2;
  keep.reserve(max_points);
  keep.push_back(0);
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t begin = 1 + b * inner / buckets;
    const std::size_t end = 1 + (b + 1) * inner / buckets;
    if (begin >= end) continue;
    const std::size_t start = keep.size();
    bool kept_gap = false;
    for (const std::vector<double>* c : channels) {
      std::size_t imin = end, imax = end;
      for (std::size_t i = begin; i < end; ++i) {
        const double v = (*c)[i];
        if (!Finite(v)) {
          if (!kept_gap) {
            keep.push_back(i);
            kept_gap = true;
          }
          continue;
        }
        if (imin == end || v < (*c)[imin]) imin = i;
        if (imax == end || v > (*c)[imax]) imax = i;
      }
      if (imin != end) keep.push_back(imin);
      if (imax != end) keep.push_back(imax);
    }
    if (channels.empty()) keep.push_back(begin);
    std::sort(keep.begin() + static_cast<std::ptrdiff_t>(start), keep.end());
    keep.erase(std::unique(keep.begin() + static_cast<std::ptrdiff_t>(start), keep.end()),
               keep.end());
  }
  keep.push_back(n - 1);
  return keep;
}

namespace {
std::vector<double> Pick(const std::vector<double>& v, const std::vector<std::size_t>& idx) {
  std::vector<double> out;
  out.reserve(idx.size());
  for (std::size_t i : idx) out.push_back(v[i]);
  return out;
}
}  // namespace

void Decimate(Series& series, std::size_t max_points, bool parametric) {
  const std::size_t n = std::min(series.x.size(), series.y.size());
  series.x.resize(n);
  series.y.resize(n);
  if (n <= max_points) return;
  std::vector<const std::vector<double>*> channels{&series.y};
  if (parametric) channels.push_back(&series.x);
  const auto idx = DecimateIndices(n, max_points, channels);
  series.x = Pick(series.x, idx);
  series.y = Pick(series.y, idx);
}

void Decimate(Band& band, std::size_t max_points) {
  const std::size_t n = std::min({band.x.size(), band.lo.size(), band.hi.size()});
  band.x.resize(n);
  band.lo.resize(n);
  band.hi.resize(n);
  if (n <= max_points) return;
  const auto idx = DecimateIndices(n, max_points, {&band.lo, &band.hi});
  band.x = Pick(band.x, idx);
  band.lo = Pick(band.lo, idx);
  band.hi = Pick(band.hi, idx);
}

std::string RenderFigure(const Figure& figure) {
  const int columns = std::max(1, figure.columns);
  const int rows = static_cast<int>((figure.panels.size() + columns - 1) / columns);
  const double width = columns * figure.panel_width;

  // Legend entries: the first occurrence of each name, across panels.
  std::vector<LegendItem> items;
  const auto known = [&](const std::string& name) {
    return name.empty() || std::any_of(items.begin(), items.end(),
                                       [&](const LegendItem& i) { return i.name == name; });
  };
  for (const Panel& p : figure.panels) {
    for (const Band& b : p.bands) {
      if (known(b.name)) continue;
      LegendItem it;
      it.kind = LegendItem::kBand;
      it.name = b.name;
      it.fill = b.color;
      it.opacity = b.opacity;
      items.push_back(it);
    }
    for (const Series& s : p.series) {
      if (known(s.name)) continue;
      LegendItem it;
      it.name = s.name;
      it.style = s.style;
      it.draw_line = s.draw_line;
      items.push_back(it);
    }
    for (const RefLine& l : p.lines) {
      if (known(l.name)) continue;
      LegendItem it;
      it.name = l.name;
      it.style = l.style;
      items.push_back(it);
    }
  }
  std::string legend;
  double lx = 10.0, ly = kTitleHeight + 8.0;
  int legend_rows = items.empty() ? 0 : 1;
  for (const LegendItem& it : items) {
    const double w = 26.0 + 6.0 + kCharWidth * static_cast<double>(Utf8Length(it.name)) + 16.0;
    if (lx + w > width - 6.0 && lx > 10.0) {
      lx = 10.0;
      ly += kLegendRow;
      ++legend_rows;
    }
    legend += LegendSwatch(it, lx, ly);
    legend += "<text x=\"" + Num(lx + 32) + "\" y=\"" + Num(ly + 4) + "\">" + EscapeXml(it.name) +
              "</text>";
    lx += w;
  }
  const double panels_top = kTitleHeight + legend_rows * kLegendRow + (legend_rows ? 4.0 : 0.0);
  const double height = panels_top + rows * figure.panel_height;

  std::string out;
  out += "<svg viewBox=\"0 0 " + Num(width) + " " + Num(height) + "\" width=\"" + Num(width) +
         "\" height=\"" + Num(height) +
         "\" font-family=\"sans-serif\" font-size=\"11\" role=\"img\">";
  out += "<title>" + EscapeXml(figure.title) + "</title>";
  out += "<text x=\"10\" y=\"17\" font-size=\"14\" font-weight=\"bold\">" +
         EscapeXml(figure.title) + "</text>";
  out += legend;
  for (std::size_t k = 0; k < figure.panels.size(); ++k) {
    const double x0 = static_cast<double>(k % columns) * figure.panel_width;
    const std::size_t row = k / columns;
    const double y0 = panels_top + static_cast<double>(row) * figure.panel_height;
    PanelRenderer r(figure.panels[k], x0, y0, figure.panel_width, figure.panel_height,
                    figure.id + "-c" + std::to_string(k));
    out += r.Render();
  }
  out += "</svg>";
  return out;
}

}  // namespace vigil::svg
