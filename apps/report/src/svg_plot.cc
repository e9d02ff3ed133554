#include "bumpless/report/svg_plot.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "bumpless/report/escape.h"
#include "bumpless/report/plot_scale.h"

namespace bumpless::report {
namespace {

// Font sizes [px].
constexpr double kTitleFont = 16.0;
constexpr double kAxisFont = 13.0;
constexpr double kTickFont = 12.0;
constexpr double kLegendFont = 12.0;
constexpr double kAnnotationFont = 11.0;
// Average advance of a sans-serif glyph per px of font size: a deliberate over-estimate (DejaVu
// Sans digits are 0.64, Liberation/Arial 0.56) so that estimated boxes never under-reserve.
constexpr double kGlyphWidth = 0.62;

constexpr double kOuterMargin = 10.0;     // chart edge to any text [px]
constexpr double kLegendRow = 18.0;       // legend row pitch [px]
constexpr double kLegendSample = 26.0;    // legend line sample length [px]
constexpr double kLegendGap = 18.0;       // between legend entries [px]
constexpr double kBottomMargin = 46.0;    // plot bottom to chart bottom: ticks + x label [px]
constexpr double kTickLength = 4.0;       // outward tick marks [px]
constexpr int kAnnotationLanes = 3;       // at most this many rows of marker/span labels
constexpr double kAnnotationLane = 14.0;  // their pitch [px]
constexpr double kAnnotationGap = 6.0;    // least horizontal gap between two labels [px]
constexpr int kTitleLines = 3;            // a longer title is cut with an ellipsis
constexpr double kTitleLine = 20.0;       // title line pitch [px]
constexpr double kXTickPitch = 75.0;      // aimed-at x tick spacing [px]
constexpr double kYTickPitch = 40.0;      // aimed-at y tick spacing [px]
constexpr double kYTickMinPitch = 22.0;   // least y tick spacing [px]
constexpr double kPadFraction = 0.05;     // y auto-range padding on each side
constexpr double kMinPlotSize = 40.0;     // smallest plot area side [px]

constexpr std::array<std::string_view, kPaletteSize> kPalette = {
    "#0072b2",  // blue
    "#d55e00",  // vermillion
    "#009e73",  // bluish green
    "#cc79a7",  // reddish purple
    "#e69f00",  // orange
    "#56b4e9",  // sky blue
    "#000000",  // black
};

std::string Px(double v) {
  return FormatFixed(v, 1);
}

std::string Int(int v) {
  return std::to_string(v);
}

/// Estimated rendered width of UTF-8 `text` at `font` px.
double TextWidth(std::string_view text, double font) {
  std::size_t glyphs = 0;
  for (const char c : text) {
    if ((static_cast<unsigned char>(c) & 0xC0) != 0x80) ++glyphs;
  }
  return static_cast<double>(glyphs) * font * kGlyphWidth;
}

/// The first `glyphs` UTF-8 code points of `text`.
std::string_view Prefix(std::string_view text, std::size_t glyphs) {
  std::size_t count = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) {
      if (count == glyphs) return text.substr(0, i);
      ++count;
    }
  }
  return text;
}

/// `text` cut to fit `max_width` at `font` px, ending in "..." (U+2026) if it was cut.
std::string Ellipsize(std::string_view text, double font, double max_width) {
  if (TextWidth(text, font) <= max_width) return std::string(text);
  const double budget = std::max(0.0, max_width - font * kGlyphWidth);
  const auto glyphs = static_cast<std::size_t>(budget / (font * kGlyphWidth));
  return std::string(Prefix(text, glyphs)) + "\u2026";
}

/// Greedy word wrap of `text` into at most `max_lines` lines of `max_width` px.
std::vector<std::string> WrapText(std::string_view text, double font, double max_width,
                                  int max_lines) {
  std::vector<std::string> words;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find(' ', start);
    if (end == std::string_view::npos) end = text.size();
    if (end > start) words.emplace_back(text.substr(start, end - start));
    start = end + 1;
  }
  std::vector<std::string> lines;
  std::string line;
  for (std::size_t w = 0; w < words.size(); ++w) {
    const std::string candidate = line.empty() ? words[w] : line + " " + words[w];
    if (line.empty() || TextWidth(candidate, font) <= max_width) {
      line = candidate;
      continue;
    }
    if (static_cast<int>(lines.size()) + 1 == max_lines) {
      line = candidate;  // last allowed line: take the rest and cut it below
      for (++w; w < words.size(); ++w) line += " " + words[w];
      break;
    }
    lines.push_back(Ellipsize(line, font, max_width));
    line = words[w];
  }
  if (!line.empty()) lines.push_back(Ellipsize(line, font, max_width));
  return lines;
}

std::string AxisTitle(const AxisSpec& axis) {
  if (axis.unit.empty()) return axis.label;
  if (axis.label.empty()) return "[" + axis.unit + "]";
  return axis.label + " [" + axis.unit + "]";
}

std::string_view DashArray(Dash dash) {
  switch (dash) {
    case Dash::kSolid:
      return "";
    case Dash::kDashed:
      return "6 4";
    case Dash::kDotted:
      return "1.5 3";
    case Dash::kDashDot:
      return "8 3 1.5 3";
  }
  return "";
}

std::string ChartName(const ChartSpec& spec) {
  return "ChartSpec '" + spec.title + "'";
}

std::string Describe(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return FormatFixed(v, 6);
}

void ValidateAxis(const ChartSpec& spec, const AxisSpec& axis, std::string_view field) {
  for (const auto& [bound, name] : {std::pair{axis.min, "min"}, std::pair{axis.max, "max"}}) {
    if (bound && !IsPlottable(*bound)) {
      throw std::invalid_argument(ChartName(spec) + ": " + std::string(field) + "." + name + " = " +
                                  Describe(*bound) + " is not a finite number");
    }
  }
  if (axis.min && axis.max) {
    const double lo = *axis.min, hi = *axis.max;
    if (!(lo < hi) || hi - lo <= 1e-9 * std::max(std::abs(lo), std::abs(hi))) {
      throw std::invalid_argument(ChartName(spec) + ": " + std::string(field) +
                                  " range [min, max] = [" + Describe(lo) + ", " + Describe(hi) +
                                  "] must have min < max (by more than 1e-9 of |max|)");
    }
  }
}

void Validate(const ChartSpec& spec) {
  if (spec.width_px < 240 || spec.width_px > 4096) {
    throw std::invalid_argument(ChartName(spec) + ": width_px = " + Int(spec.width_px) +
                                " must be in [240, 4096]");
  }
  if (spec.height_px < 160 || spec.height_px > 4096) {
    throw std::invalid_argument(ChartName(spec) + ": height_px = " + Int(spec.height_px) +
                                " must be in [160, 4096]");
  }
  ValidateAxis(spec, spec.x_axis, "x_axis");
  ValidateAxis(spec, spec.y_axis, "y_axis");
  for (std::size_t i = 0; i < spec.series.size(); ++i) {
    const Series& s = spec.series[i];
    if (s.x.size() != s.y.size()) {
      throw std::invalid_argument(ChartName(spec) + ": series[" + std::to_string(i) + "] '" +
                                  s.name + "' has " + std::to_string(s.x.size()) +
                                  " x values but " + std::to_string(s.y.size()) + " y values");
    }
  }
  for (std::size_t i = 0; i < spec.markers.size(); ++i) {
    if (!IsPlottable(spec.markers[i].x)) {
      throw std::invalid_argument(ChartName(spec) + ": markers[" + std::to_string(i) + "].x = " +
                                  Describe(spec.markers[i].x) + " is not a finite number");
    }
  }
  for (std::size_t i = 0; i < spec.spans.size(); ++i) {
    const XSpan& span = spec.spans[i];
    const std::string name = "spans[" + std::to_string(i) + "]";
    if (!IsPlottable(span.x_begin) || !IsPlottable(span.x_end)) {
      throw std::invalid_argument(ChartName(spec) + ": " + name + " bounds [" +
                                  Describe(span.x_begin) + ", " + Describe(span.x_end) +
                                  "] are not finite numbers");
    }
    if (span.x_end < span.x_begin) {
      throw std::invalid_argument(ChartName(spec) + ": " + name +
                                  ".x_end = " + Describe(span.x_end) +
                                  " is less than x_begin = " + Describe(span.x_begin));
    }
  }
}

struct Range {
  double lo = 0.0;
  double hi = 1.0;
};

/// Half-width used to open up a degenerate range around `centre`.
double OpeningHalfWidth(double centre) {
  return std::abs(centre) >= 1e-200 ? 0.05 * std::abs(centre) : 1.0;
}

bool TooNarrow(double lo, double hi) {
  return !(hi - lo > 1e-9 * std::max(std::abs(lo), std::abs(hi))) || hi - lo < 1e-200;
}

/// Axis range from its fixed bounds and the data extent (have_data false: no data).
Range ResolveRange(const AxisSpec& axis, bool have_data, Range data, double pad_fraction) {
  if (axis.min && axis.max) return {*axis.min, *axis.max};
  Range r = have_data ? data : Range{0.0, 1.0};
  if (TooNarrow(r.lo, r.hi)) {
    const double centre = 0.5 * (r.lo + r.hi);
    const double half = OpeningHalfWidth(centre);
    r = {centre - half, centre + half};
  } else {
    const double pad = (r.hi - r.lo) * pad_fraction;
    r = {r.lo - pad, r.hi + pad};
  }
  if (axis.min) {
    r.lo = *axis.min;
    if (TooNarrow(r.lo, r.hi)) r.hi = r.lo + 2.0 * OpeningHalfWidth(r.lo);
  }
  if (axis.max) {
    r.hi = *axis.max;
    if (TooNarrow(r.lo, r.hi)) r.lo = r.hi - 2.0 * OpeningHalfWidth(r.hi);
  }
  return r;
}

/// Extent of the plottable points of all series; y only where x lies in `x_window` (if set).
bool DataExtent(const ChartSpec& spec, bool use_y, const Range* x_window, Range* extent) {
  bool any = false;
  for (const Series& s : spec.series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const double xv = s.x[i], yv = s.y[i];
      if (!IsPlottable(xv) || !IsPlottable(yv)) continue;
      if (x_window && (xv < x_window->lo || xv > x_window->hi)) continue;
      const double v = use_y ? yv : xv;
      if (!any) {
        *extent = {v, v};
        any = true;
      } else {
        extent->lo = std::min(extent->lo, v);
        extent->hi = std::max(extent->hi, v);
      }
    }
  }
  return any;
}

struct Axis {
  Range range;
  TickSet ticks;
  std::vector<std::string> labels;
};

Axis MakeAxis(Range range, int target_count) {
  Axis axis{range, NiceTicks(range.lo, range.hi, std::max(1, target_count)), {}};
  axis.labels = FormatTickLabels(axis.ticks);
  return axis;
}

double WidestLabel(const std::vector<std::string>& labels, double font) {
  double widest = 0.0;
  for (const std::string& label : labels) widest = std::max(widest, TextWidth(label, font));
  return widest;
}

/// Maps a data value to a pixel offset in [0, length] (clamped far outside, for huge values).
double ToPixel(double v, Range r, double length, bool flip) {
  double t = (v - r.lo) / (r.hi - r.lo);
  if (flip) t = 1.0 - t;
  return std::clamp(t, -4.0, 5.0) * length;
}

struct LegendEntry {
  std::size_t series = 0;
  double x = 0.0;
  double y = 0.0;  // baseline
};

struct Label {
  std::string text;
  double anchor_x = 0.0;  // text x
  bool end_anchor = false;
  double left = 0.0;
  double right = 0.0;
  int lane = -1;  // -1: no free lane, not drawn
};

LineStyle SeriesStyle(const Series& s, std::size_t index) {
  LineStyle style = PaletteStyle(s.palette_index.value_or(index));
  if (s.dash) style.dash = *s.dash;
  return style;
}

void AppendStrokeStyle(std::string& out, const LineStyle& style) {
  out += " stroke=\"";
  out += style.colour;
  out += "\"";
  const std::string_view dash = DashArray(style.dash);
  if (!dash.empty()) {
    out += " stroke-dasharray=\"";
    out += dash;
    out += "\"";
  }
}

}  // namespace

LineStyle PaletteStyle(std::size_t index) {
  constexpr std::array<Dash, 4> kDashes = {Dash::kSolid, Dash::kDashed, Dash::kDotted,
                                           Dash::kDashDot};
  return {kPalette[index % kPaletteSize], kDashes[(index / kPaletteSize) % kDashes.size()]};
}

std::string RenderSvg(const ChartSpec& spec) {
  Validate(spec);
  const double width = spec.width_px;
  const double height = spec.height_px;

  // Ranges.
  Range x_data;
  const bool have_x = DataExtent(spec, false, nullptr, &x_data);
  const Range x_range = ResolveRange(spec.x_axis, have_x, x_data, 0.0);
  Range y_data;
  const bool have_y = DataExtent(spec, true, &x_range, &y_data);
  const Range y_range = ResolveRange(spec.y_axis, have_y, y_data, kPadFraction);

  // Vertical layout: title, legend rows, plot.
  double cursor = kOuterMargin;
  double title_baseline = 0.0;
  std::vector<std::string> title_lines;
  if (!spec.title.empty()) {
    title_lines = WrapText(spec.title, kTitleFont, width - 2.0 * kOuterMargin, kTitleLines);
    title_baseline = cursor + kTitleFont * 0.8;
    cursor += kTitleFont + 8.0 + kTitleLine * static_cast<double>(title_lines.size() - 1);
  }
  std::vector<LegendEntry> legend;
  {
    const double legend_top = cursor;
    const double max_bottom = height - kBottomMargin - kMinPlotSize - 8.0;
    double x = kOuterMargin;
    double row_top = legend_top;
    bool row_used = false;
    for (std::size_t i = 0; i < spec.series.size(); ++i) {
      if (spec.series[i].name.empty()) continue;
      const double entry = kLegendSample + 6.0 + TextWidth(spec.series[i].name, kLegendFont);
      if (row_used && x + entry > width - kOuterMargin) {
        if (row_top + 2.0 * kLegendRow > max_bottom) break;  // no room: legend truncated
        row_top += kLegendRow;
        x = kOuterMargin;
      }
      legend.push_back({i, x, row_top + kLegendFont * 0.85});
      row_used = true;
      x += entry + kLegendGap;
    }
    if (row_used) cursor = row_top + kLegendRow + 2.0;
  }
  const double plot_top = cursor + kTickFont * 0.5;
  const double plot_h = std::max(kMinPlotSize, height - kBottomMargin - plot_top);
  const double plot_bottom = plot_top + plot_h;

  // Horizontal layout: y tick labels decide the left margin; x tick labels must not overlap.
  int y_target = std::max(1, static_cast<int>(std::lround(plot_h / kYTickPitch)));
  Axis y_axis = MakeAxis(y_range, y_target);
  while (y_target > 1 && plot_h * y_axis.ticks.step / (y_range.hi - y_range.lo) < kYTickMinPitch) {
    y_axis = MakeAxis(y_range, --y_target);
  }
  const double y_label_room = AxisTitle(spec.y_axis).empty() ? 0.0 : kAxisFont + 6.0;
  const double plot_left =
      kOuterMargin + y_label_room + WidestLabel(y_axis.labels, kTickFont) + kTickLength + 6.0;
  double right_margin = 16.0;
  double plot_w = std::max(kMinPlotSize, width - plot_left - right_margin);
  int x_target = std::max(1, static_cast<int>(std::lround(plot_w / kXTickPitch)));
  Axis x_axis = MakeAxis(x_range, x_target);
  for (int attempt = 0; attempt < 2; ++attempt) {
    while (x_target > 1) {
      const double step_px = plot_w * x_axis.ticks.step / (x_range.hi - x_range.lo);
      if (WidestLabel(x_axis.labels, kTickFont) + 12.0 <= step_px) break;
      x_axis = MakeAxis(x_range, --x_target);
    }
    // The last label is centred on its tick: keep it inside the chart.
    if (x_axis.ticks.values.empty()) break;
    const double last_px = plot_left + ToPixel(x_axis.ticks.values.back(), x_range, plot_w, false);
    const double overhang =
        last_px + 0.5 * TextWidth(x_axis.labels.back(), kTickFont) + 4.0 - width;
    if (overhang <= 0.0) break;
    right_margin += overhang;
    plot_w = std::max(kMinPlotSize, width - plot_left - right_margin);
  }
  const double plot_right = plot_left + plot_w;
  const auto px_x = [&](double v) { return plot_left + ToPixel(v, x_range, plot_w, false); };
  const auto px_y = [&](double v) { return plot_top + ToPixel(v, y_range, plot_h, true); };

  std::string out;
  out.reserve(16384);
  const std::string w = Int(spec.width_px), h = Int(spec.height_px);
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + w + "\" height=\"" + h +
         "\" viewBox=\"0 0 " + w + " " + h +
         "\" font-family=\"sans-serif\" role=\"img\" aria-label=\"" + EscapeXml(spec.title) +
         "\">\n";
  if (!spec.title.empty()) out += "<title>" + EscapeXml(spec.title) + "</title>\n";
  out += "<rect width=\"" + w + "\" height=\"" + h + "\" fill=\"#ffffff\"/>\n";

  // Shaded spans (behind the grid and the data).
  std::vector<Label> labels;
  out += "<g class=\"spans\" fill=\"#808080\" fill-opacity=\"0.16\">\n";
  for (const XSpan& span : spec.spans) {
    if (span.x_end < x_range.lo || span.x_begin > x_range.hi) continue;
    const double left = std::max(plot_left, px_x(span.x_begin));
    const double right = std::min(plot_right, px_x(span.x_end));
    out += "<rect x=\"" + Px(left) + "\" y=\"" + Px(plot_top) + "\" width=\"" +
           Px(std::max(right - left, 1.0)) + "\" height=\"" + Px(plot_h) + "\"" +
           (span.label.empty() ? "/>\n" : "><title>" + EscapeXml(span.label) + "</title></rect>\n");
    if (!span.label.empty()) {
      Label label{.text = span.label, .anchor_x = left + 3.0};
      if (label.anchor_x + TextWidth(span.label, kAnnotationFont) > plot_right - 2.0) {
        label.anchor_x = right - 3.0;
        label.end_anchor = true;
      }
      labels.push_back(std::move(label));
    }
  }
  out += "</g>\n";

  // Grid and frame.
  out +=
      "<g class=\"grid\" stroke=\"#e0e0e0\" stroke-width=\"1\" "
      "shape-rendering=\"crispEdges\">\n";
  for (const double v : x_axis.ticks.values) {
    const std::string x = Px(px_x(v));
    out += "<line x1=\"" + x + "\" y1=\"" + Px(plot_top) + "\" x2=\"" + x + "\" y2=\"" +
           Px(plot_bottom) + "\"/>\n";
  }
  for (const double v : y_axis.ticks.values) {
    const std::string y = Px(px_y(v));
    out += "<line x1=\"" + Px(plot_left) + "\" y1=\"" + y + "\" x2=\"" + Px(plot_right) +
           "\" y2=\"" + y + "\"/>\n";
  }
  out += "</g>\n";

  // Series, clipped to the plot area by a nested viewport.
  const std::size_t columns = static_cast<std::size_t>(std::max(1.0, std::floor(plot_w)));
  out += "<svg x=\"" + Px(plot_left) + "\" y=\"" + Px(plot_top) + "\" width=\"" + Px(plot_w) +
         "\" height=\"" + Px(plot_h) + "\" viewBox=\"0 0 " + Px(plot_w) + " " + Px(plot_h) +
         "\" overflow=\"hidden\">\n";
  for (std::size_t i = 0; i < spec.series.size(); ++i) {
    const Series& s = spec.series[i];
    const auto polylines = DecimateMinMax(s.x, s.y, x_range.lo, x_range.hi, columns);
    if (polylines.empty()) continue;
    std::string d;
    for (const auto& polyline : polylines) {
      std::string previous;
      std::size_t emitted = 0;
      for (const std::size_t k : polyline) {
        std::string point = Px(ToPixel(s.x[k], x_range, plot_w, false)) + " " +
                            Px(ToPixel(s.y[k], y_range, plot_h, true));
        if (point == previous) continue;
        if (emitted == 0) {
          d += (d.empty() ? "M" : " M") + point;
        } else {
          d += (emitted == 1 ? "L" : " ") + point;
        }
        previous = std::move(point);
        ++emitted;
      }
      if (emitted == 1) d += "h0";  // a lone point: drawn as a dot by the round cap
    }
    out += "<path class=\"series\" fill=\"none\"";
    AppendStrokeStyle(out, SeriesStyle(s, i));
    out += " stroke-width=\"1.5\" stroke-linejoin=\"round\" stroke-linecap=\"round\" d=\"" + d +
           "\"/>\n";
  }
  out += "</svg>\n";

  // Markers.
  out += "<g class=\"markers\" stroke=\"#333333\" stroke-width=\"1\" stroke-dasharray=\"4 3\">\n";
  for (const Marker& marker : spec.markers) {
    if (marker.x < x_range.lo || marker.x > x_range.hi) continue;
    const double x = px_x(marker.x);
    out += "<line x1=\"" + Px(x) + "\" y1=\"" + Px(plot_top) + "\" x2=\"" + Px(x) + "\" y2=\"" +
           Px(plot_bottom) + "\"" +
           (marker.label.empty() ? "/>\n"
                                 : "><title>" + EscapeXml(marker.label) + "</title></line>\n");
    if (!marker.label.empty()) {
      Label label{.text = marker.label, .anchor_x = x + 3.0};
      if (label.anchor_x + TextWidth(marker.label, kAnnotationFont) > plot_right - 2.0) {
        label.anchor_x = x - 3.0;
        label.end_anchor = true;
      }
      labels.push_back(std::move(label));
    }
  }
  out += "</g>\n";

  // Frame and outward tick marks.
  out += "<rect x=\"" + Px(plot_left) + "\" y=\"" + Px(plot_top) + "\" width=\"" + Px(plot_w) +
         "\" height=\"" + Px(plot_h) +
         "\" fill=\"none\" stroke=\"#555555\" stroke-width=\"1\" "
         "shape-rendering=\"crispEdges\"/>\n";
  out += "<g stroke=\"#555555\" stroke-width=\"1\" shape-rendering=\"crispEdges\">\n";
  for (const double v : x_axis.ticks.values) {
    const std::string x = Px(px_x(v));
    out += "<line x1=\"" + x + "\" y1=\"" + Px(plot_bottom) + "\" x2=\"" + x + "\" y2=\"" +
           Px(plot_bottom + kTickLength) + "\"/>\n";
  }
  for (const double v : y_axis.ticks.values) {
    const std::string y = Px(px_y(v));
    out += "<line x1=\"" + Px(plot_left - kTickLength) + "\" y1=\"" + y + "\" x2=\"" +
           Px(plot_left) + "\" y2=\"" + y + "\"/>\n";
  }
  out += "</g>\n";

  // Tick labels.
  out += "<g class=\"ticks\" font-size=\"" + Px(kTickFont) + "\" fill=\"#222222\">\n";
  for (std::size_t k = 0; k < x_axis.ticks.values.size(); ++k) {
    out += "<text x=\"" + Px(px_x(x_axis.ticks.values[k])) + "\" y=\"" +
           Px(plot_bottom + kTickLength + kTickFont + 1.0) + "\" text-anchor=\"middle\">" +
           EscapeXml(x_axis.labels[k]) + "</text>\n";
  }
  for (std::size_t k = 0; k < y_axis.ticks.values.size(); ++k) {
    out += "<text x=\"" + Px(plot_left - kTickLength - 3.0) + "\" y=\"" +
           Px(px_y(y_axis.ticks.values[k]) + kTickFont * 0.35) + "\" text-anchor=\"end\">" +
           EscapeXml(y_axis.labels[k]) + "</text>\n";
  }
  out += "</g>\n";

  // Axis titles.
  out += "<g class=\"axis-labels\" font-size=\"" + Px(kAxisFont) +
         "\" fill=\"#111111\" text-anchor=\"middle\">\n";
  const std::string x_title = AxisTitle(spec.x_axis);
  if (!x_title.empty()) {
    out += "<text x=\"" + Px(plot_left + 0.5 * plot_w) + "\" y=\"" + Px(height - 10.0) + "\">" +
           EscapeXml(x_title) + "</text>\n";
  }
  const std::string y_title = AxisTitle(spec.y_axis);
  if (!y_title.empty()) {
    out += "<text transform=\"translate(" + Px(kOuterMargin + kAxisFont * 0.8) + " " +
           Px(plot_top + 0.5 * plot_h) + ") rotate(-90)\">" + EscapeXml(y_title) + "</text>\n";
  }
  out += "</g>\n";

  // Marker and span labels, in lanes so that neighbours do not overlap.
  for (Label& label : labels) {
    const double text_w = TextWidth(label.text, kAnnotationFont);
    label.left = label.end_anchor ? label.anchor_x - text_w : label.anchor_x;
    label.right = label.left + text_w;
  }
  std::stable_sort(labels.begin(), labels.end(),
                   [](const Label& a, const Label& b) { return a.left < b.left; });
  // Lanes: the first one where the label fits after its predecessor; none free: not drawn
  // (the marker or span still carries the label as its tooltip).
  const int lanes =
      std::clamp(static_cast<int>(0.5 * plot_h / kAnnotationLane), 1, kAnnotationLanes);
  std::array<double, kAnnotationLanes> lane_end;
  lane_end.fill(-1e9);
  std::size_t hidden = 0;
  for (Label& label : labels) {
    for (int lane = 0; lane < lanes; ++lane) {
      if (lane_end[lane] + kAnnotationGap <= label.left) {
        label.lane = lane;
        lane_end[lane] = label.right;
        break;
      }
    }
    if (label.lane < 0) ++hidden;
  }
  out += "<g class=\"annotations\" font-size=\"" + Px(kAnnotationFont) +
         "\" fill=\"#111111\" stroke=\"#ffffff\" stroke-width=\"3\" stroke-linejoin=\"round\" "
         "paint-order=\"stroke\">\n";
  for (const Label& label : labels) {
    if (label.lane < 0) continue;
    out += "<text x=\"" + Px(label.anchor_x) + "\" y=\"" +
           Px(plot_top + kAnnotationFont + 2.0 + label.lane * kAnnotationLane) + "\"" +
           (label.end_anchor ? " text-anchor=\"end\"" : "") + ">" + EscapeXml(label.text) +
           "</text>\n";
  }
  if (hidden > 0) {
    // Say so in the bottom right corner of the plot area.
    out += "<text class=\"note\" x=\"" + Px(plot_right - 4.0) + "\" y=\"" + Px(plot_bottom - 5.0) +
           "\" text-anchor=\"end\" fill=\"#555555\">" + std::to_string(hidden) +
           (hidden == 1 ? " label" : " labels") + " hidden (overlap)</text>\n";
  }
  out += "</g>\n";

  // Legend.
  if (!legend.empty()) {
    out += "<g class=\"legend\" font-size=\"" + Px(kLegendFont) + "\" fill=\"#111111\">\n";
    for (const LegendEntry& entry : legend) {
      const Series& s = spec.series[entry.series];
      const double mid = entry.y - kLegendFont * 0.33;
      out += "<line x1=\"" + Px(entry.x) + "\" y1=\"" + Px(mid) + "\" x2=\"" +
             Px(entry.x + kLegendSample) + "\" y2=\"" + Px(mid) + "\"";
      AppendStrokeStyle(out, SeriesStyle(s, entry.series));
      out += " stroke-width=\"2\"/>\n";
      out += "<text x=\"" + Px(entry.x + kLegendSample + 6.0) + "\" y=\"" + Px(entry.y) + "\">" +
             EscapeXml(s.name) + "</text>\n";
    }
    out += "</g>\n";
  }

  for (std::size_t k = 0; k < title_lines.size(); ++k) {
    out += "<text class=\"title\" x=\"" + Px(kOuterMargin) + "\" y=\"" +
           Px(title_baseline + kTitleLine * static_cast<double>(k)) + "\" font-size=\"" +
           Px(kTitleFont) + "\" font-weight=\"bold\" fill=\"#111111\">" +
           EscapeXml(title_lines[k]) + "</text>\n";
  }
  out += "</svg>\n";
  return out;
}

}  // namespace bumpless::report
