// SVG line charts written by the project: one function, RenderSvg(ChartSpec) -> standalone SVG.
//
// Output: a single <svg> element (xmlns set, no XML declaration, so it is valid both as a .svg
// file and inline in HTML) with width/height in px and a viewBox of the same size, so it scales.
// No scripts, no external resources, no ids (several charts can be inlined in one page). Text
// uses font-family sans-serif with sizes in px (title 16, axis labels 13, ticks and legend 12,
// annotations 11), readable when a 860 px chart is printed at 17 cm width.
//
// Layout (px): title at the top left; the legend in rows under it (never over the data); the
// plot area below, framed, with 1-2-5 grid lines and tick labels (plot_scale.h); axis labels
// "label [unit]" under the x axis and rotated left of the y axis. Vertical markers are dashed
// lines with their label at the top of the plot area; shaded spans are translucent grey bands
// with their label at their left edge. Labels are stacked in up to 3 lanes so that neighbours
// do not overlap, and drawn with a white halo over the data.
//
// Ranges: a fixed AxisSpec::min/max is used as given. Otherwise x spans the finite data
// exactly, and y spans the finite data whose x is inside the x range, padded by 5 % on each
// side. Empty data gives [0, 1]; a constant gives c +- max(|c| 5 %, 1e-12 ... 1) (see
// svg_plot.cc). Lines are clipped to the plot area (nested <svg>, overflow hidden).
//
// Data: each series is decimated per pixel column with min/max preservation (plot_scale.h), so
// 1e5 points give at most ~4 points per px column and peaks survive. NaN/inf points are skipped
// and break the line. Coordinates are written with 1 decimal (0.1 px).
//
// Determinism: the same spec gives the same bytes (no clock, no randomness, no locale; numbers
// via std::to_chars). Text is escaped with EscapeXml (escape.h).
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace bumpless::report {

/// Dash pattern of a series line (stroke-dasharray in px: none, "6 4", "1.5 3", "8 3 1.5 3").
enum class Dash { kSolid, kDashed, kDotted, kDashDot };

/// Colour and dash of one line.
struct LineStyle {
  std::string_view colour;  // "#rrggbb"
  Dash dash = Dash::kSolid;
};

/// Number of distinct palette colours (Okabe-Ito, colour-blind safe, readable on white).
inline constexpr std::size_t kPaletteSize = 7;

/// Default style of palette entry `index`: colour index % kPaletteSize, dash cycling
/// solid, dashed, dotted, dash-dot every kPaletteSize entries.
LineStyle PaletteStyle(std::size_t index);

/// One axis: quantity, unit and optional fixed range.
struct AxisSpec {
  std::string label;          // quantity, e.g. "t" or "position"
  std::string unit;           // e.g. "s"; rendered "t [s]"; empty: no brackets
  std::optional<double> min;  // fixed lower bound [unit]; nullopt: from the data
  std::optional<double> max;  // fixed upper bound [unit]; nullopt: from the data
};

/// One line. x and y are views: the data must outlive the RenderSvg call.
struct Series {
  std::string name;                          // legend text; empty: not in the legend
  std::span<const double> x;                 // [x unit], same size as y
  std::span<const double> y;                 // [y unit]
  std::optional<std::size_t> palette_index;  // nullopt: the series' index in ChartSpec::series
  std::optional<Dash> dash;                  // nullopt: the palette entry's dash
};

/// A vertical line at x (e.g. a switching instant).
struct Marker {
  double x = 0.0;  // [x unit]
  std::string label;
};

/// A shaded band x_begin <= x <= x_end over the full plot height (e.g. a dead zone).
struct XSpan {
  double x_begin = 0.0;  // [x unit]
  double x_end = 0.0;    // [x unit], >= x_begin
  std::string label;
};

/// Everything one chart shows.
struct ChartSpec {
  std::string title;
  AxisSpec x_axis;
  AxisSpec y_axis;
  std::vector<Series> series;
  std::vector<Marker> markers;
  std::vector<XSpan> spans;
  int width_px = 860;   // [px], 240 ... 4096
  int height_px = 380;  // [px], 160 ... 4096
};

/// The chart as a standalone SVG document (see the header comment).
/// @throws std::invalid_argument naming the chart (title) and the field when: width_px or
///         height_px is out of range; an axis min/max is not finite or min >= max; a series has
///         x.size() != y.size(); a marker x or span bound is not finite; a span has
///         x_end < x_begin. Degenerate data (empty, constant, single point, NaN/inf) is not
///         an error.
std::string RenderSvg(const ChartSpec& spec);

}  // namespace bumpless::report
