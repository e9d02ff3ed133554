// Tests of the report kit's charts (plot_scale.h, svg_plot.h) and HTML builder (html.h).
#include <algorithm>
#include <cmath>
#include <limits>
#include <locale>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/report/escape.h"
#include "bumpless/report/html.h"
#include "bumpless/report/plot_scale.h"
#include "bumpless/report/svg_plot.h"
#include "report_test_util.h"
#include "test_files.h"

namespace bumpless::report {
namespace {

using app::testing::TempDir;
using app::testing::WriteText;
using testing::CommandResult;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::RunCommand;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// xmllint in XML mode on `text`: exit code and diagnostics.
CommandResult XmlLint(const std::string& text, const std::string& mode_flags = "") {
  TempDir dir;
  const auto file = dir.path() / "doc.xml";
  WriteText(file, text);
  return RunCommand("xmllint " + mode_flags + " --noout '" + file.string() + "'", dir.path());
}

/// The d attributes of the <path class="series"> elements, in order.
std::vector<std::string> SeriesPaths(const std::string& svg) {
  std::vector<std::string> paths;
  const std::string open = "<path class=\"series\"";
  for (std::size_t at = svg.find(open); at != std::string::npos; at = svg.find(open, at + 1)) {
    const std::size_t d = svg.find(" d=\"", at);
    const std::size_t end = svg.find('"', d + 4);
    paths.push_back(svg.substr(d + 4, end - d - 4));
  }
  return paths;
}

/// (x, y) pixel pairs of a path d string ("M1 2L3 4 5 6 M7 8h0").
std::vector<std::pair<double, double>> PathPoints(const std::string& d) {
  std::string numbers;
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (d.compare(i, 2, "h0") == 0) {
      ++i;  // "h0": a zero-length segment, no new point
      continue;
    }
    numbers += (d[i] == 'M' || d[i] == 'L') ? ' ' : d[i];
  }
  std::istringstream in(numbers);
  std::vector<double> values;
  double v = 0.0;
  while (in >> v) values.push_back(v);
  std::vector<std::pair<double, double>> points;
  for (std::size_t i = 0; i + 1 < values.size(); i += 2) {
    points.emplace_back(values[i], values[i + 1]);
  }
  return points;
}

std::size_t Count(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t at = text.find(needle); at != std::string::npos;
       at = text.find(needle, at + needle.size())) {
    ++n;
  }
  return n;
}

// ---------------------------------------------------------------------------------------------
// Ticks

TEST(NiceTicksTest, KnownRanges) {
  const TickSet unit = NiceTicks(0.0, 1.0, 5);  // raw 0.2
  EXPECT_EQ(unit.mantissa, 2);
  EXPECT_EQ(unit.exponent, -1);
  EXPECT_THAT(unit.values, ::testing::ElementsAre(0.0, 0.2, 0.4, 0.6, 0.8, 1.0));
  EXPECT_THAT(FormatTickLabels(unit),
              ::testing::ElementsAre("0.0", "0.2", "0.4", "0.6", "0.8", "1.0"));

  const TickSet offset = NiceTicks(-3.7, 12.1, 8);  // raw 1.975: nearest 2
  EXPECT_EQ(offset.step, 2.0);
  EXPECT_THAT(FormatTickLabels(offset),
              ::testing::ElementsAre("-2", "0", "2", "4", "6", "8", "10", "12"));

  // Small and large magnitudes switch to compact scientific labels.
  EXPECT_EQ(NiceTicks(0.0, 10.0, 3).step, 5.0);  // raw 3.33 > sqrt(10)
  EXPECT_EQ(NiceTicks(0.0, 10.0, 4).step, 2.0);  // raw 2.5 < sqrt(10)
  EXPECT_EQ(NiceTicks(0.0, 10.0, 7).step, 2.0);  // raw 1.43 > sqrt(2)
  EXPECT_EQ(NiceTicks(0.0, 10.0, 8).step, 1.0);  // raw 1.25 < sqrt(2)
  EXPECT_THAT(FormatTickLabels(NiceTicks(0.0, 4e-5, 4)),
              ::testing::ElementsAre("0", "1e-5", "2e-5", "3e-5", "4e-5"));
  EXPECT_THAT(FormatTickLabels(NiceTicks(1e6, 3.2e6, 5)),
              ::testing::ElementsAre("1e6", "1.5e6", "2e6", "2.5e6", "3e6"));
  // Moderate ones stay fixed, with the decimals of the step.
  EXPECT_THAT(FormatTickLabels(NiceTicks(99.9985, 100.0015, 3)),
              ::testing::ElementsAre("99.999", "100.000", "100.001"));
}

TEST(NiceTicksTest, StepsAre125AndCoverTheRange) {
  // Deterministic sweep over magnitudes, offsets and target counts.
  const std::vector<double> origins = {-1234.5, -1.0, -1e-7, 0.0, 0.3, 7.77e3, 2.5e8};
  int checked = 0;
  for (const double origin : origins) {
    for (double span = 1e-6; span < 1e7; span *= 3.3) {
      if (span <= 1e-9 * std::abs(origin)) continue;  // too narrow for its magnitude
      for (int target = 1; target <= 12; ++target) {
        const double lo = origin, hi = origin + span;
        const TickSet ticks = NiceTicks(lo, hi, target);
        SCOPED_TRACE(::testing::Message() << "lo=" << lo << " hi=" << hi << " n=" << target);
        ASSERT_TRUE(ticks.mantissa == 1 || ticks.mantissa == 2 || ticks.mantissa == 5);
        EXPECT_NEAR(ticks.step, ticks.mantissa * std::pow(10.0, ticks.exponent),
                    1e-12 * ticks.step);
        ASSERT_GE(ticks.values.size(), 2u);
        const double raw = span / target;
        if (ticks.step < 0.63 * raw) {
          // Stepped down from the nearest step: only because the next larger 1-2-5 step has
          // fewer than two multiples in the range.
          const double larger = ticks.step * (ticks.mantissa == 2 ? 2.5 : 2.0);
          EXPECT_LT(std::floor(hi / larger) - std::ceil(lo / larger) + 1.0, 2.0);
        } else {
          EXPECT_LT(ticks.step, 1.59 * raw);  // nearest 1-2-5 value on a log scale
        }
        // Admits the end points up to the rounding of values of magnitude |lo|, |hi|.
        const double eps = 1e-9 * ticks.step + 1e-15 * std::max(std::abs(lo), std::abs(hi));
        EXPECT_GE(ticks.values.front(), lo - eps);
        EXPECT_LE(ticks.values.back(), hi + eps);
        EXPECT_LT(ticks.values.front() - lo, ticks.step + eps);  // covers the start
        EXPECT_LT(hi - ticks.values.back(), ticks.step + eps);   // covers the end
        for (std::size_t k = 1; k < ticks.values.size(); ++k) {
          EXPECT_NEAR(ticks.values[k] - ticks.values[k - 1], ticks.step,
                      1e-9 * std::max(ticks.step, std::abs(ticks.values[k])));
        }
        const auto labels = FormatTickLabels(ticks);
        EXPECT_EQ(std::set<std::string>(labels.begin(), labels.end()).size(), labels.size())
            << "tick labels must be distinct";
        for (const auto& label : labels) {
          const bool negative_zero =
              label.front() == '-' && label.find_first_not_of("0.", 1) == std::string::npos;
          EXPECT_FALSE(negative_zero) << label;
        }
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(NiceTicksTest, AlwaysAtLeastTwoTicks) {
  // Step 1 would leave no multiple inside [0.1, 0.9]; 0.5 leaves one; 0.2 gives four.
  const TickSet ticks = NiceTicks(0.1, 0.9, 1);
  EXPECT_EQ(ticks.step, 0.2);
  EXPECT_THAT(ticks.values, ::testing::ElementsAre(0.2, 0.4, 0.6, 0.8));
}

TEST(NiceTicksTest, RejectsBadRanges) {
  EXPECT_THROW(NiceTicks(1.0, 1.0, 5), std::invalid_argument);
  EXPECT_THROW(NiceTicks(2.0, 1.0, 5), std::invalid_argument);
  EXPECT_THROW(NiceTicks(kNaN, 1.0, 5), std::invalid_argument);
  EXPECT_THROW(NiceTicks(0.0, kInf, 5), std::invalid_argument);
  EXPECT_THROW(NiceTicks(0.0, 1.0, 0), std::invalid_argument);
  EXPECT_THROW(NiceTicks(1e9, 1e9 + 1e-6, 5), std::invalid_argument);
}

TEST(FormatFixedTest, TrimsZerosAndNeverWritesMinusZero) {
  EXPECT_EQ(FormatFixed(12.30, 1), "12.3");
  EXPECT_EQ(FormatFixed(12.0, 1), "12");
  EXPECT_EQ(FormatFixed(-0.04, 1), "0");
  EXPECT_EQ(FormatFixed(-0.0, 1), "0");
  EXPECT_EQ(FormatFixed(-3.25, 1), "-3.2");  // round-half-even of the exact binary value
  EXPECT_EQ(FormatFixed(kNaN, 1), "0");
}

// ---------------------------------------------------------------------------------------------
// Decimation

TEST(DecimateTest, KeepsGlobalExtremesAndBoundsThePointCount) {
  constexpr std::size_t kN = 100000;
  constexpr std::size_t kColumns = 800;
  std::vector<double> x(kN), y(kN);
  std::uint64_t state = 12345;  // fixed-seed LCG noise
  for (std::size_t i = 0; i < kN; ++i) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const double noise = static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5;
    x[i] = static_cast<double>(i) * 1e-4;
    y[i] = std::sin(x[i] * 7.0) + 0.1 * noise;
  }
  y[31337] = 5.0;  // narrow peaks: one sample wide
  y[77777] = -4.0;
  const auto polylines = DecimateMinMax(x, y, x.front(), x.back(), kColumns);
  ASSERT_EQ(polylines.size(), 1u);
  const auto& kept = polylines[0];
  EXPECT_LE(kept.size(), 4 * (kColumns + 2));
  EXPECT_GE(kept.size(), kColumns);  // at least one point per column
  EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end()));
  const auto argmax = static_cast<std::size_t>(std::max_element(y.begin(), y.end()) - y.begin());
  const auto argmin = static_cast<std::size_t>(std::min_element(y.begin(), y.end()) - y.begin());
  EXPECT_EQ(argmax, 31337u);
  EXPECT_EQ(argmin, 77777u);
  EXPECT_TRUE(std::binary_search(kept.begin(), kept.end(), argmax));
  EXPECT_TRUE(std::binary_search(kept.begin(), kept.end(), argmin));
  EXPECT_TRUE(std::binary_search(kept.begin(), kept.end(), std::size_t{0}));
  EXPECT_TRUE(std::binary_search(kept.begin(), kept.end(), kN - 1));
}

TEST(DecimateTest, KeepsExtremesOfEveryColumn) {
  // 10 columns, 100 points each; each column's own min and max must be kept.
  std::vector<double> x(1000), y(1000);
  for (std::size_t i = 0; i < x.size(); ++i) {
    x[i] = static_cast<double>(i);
    y[i] = static_cast<double>((i * 37) % 101);
  }
  const auto polylines = DecimateMinMax(x, y, 0.0, 1000.0, 10);
  ASSERT_EQ(polylines.size(), 1u);
  for (std::size_t c = 0; c < 10; ++c) {
    const auto first = y.begin() + static_cast<long>(c * 100);
    const auto last = first + 100;
    const auto lo = static_cast<std::size_t>(std::min_element(first, last) - y.begin());
    const auto hi = static_cast<std::size_t>(std::max_element(first, last) - y.begin());
    EXPECT_TRUE(std::binary_search(polylines[0].begin(), polylines[0].end(), lo)) << c;
    EXPECT_TRUE(std::binary_search(polylines[0].begin(), polylines[0].end(), hi)) << c;
  }
  EXPECT_LE(polylines[0].size(), 40u);
}

TEST(DecimateTest, NonFinitePointsAreSkippedAndBreakTheLine) {
  const std::vector<double> x = {0, 1, 2, 3, 4, kInf, 6, 7};
  const std::vector<double> y = {0, 1, kNaN, 3, 4, 5, 1e301, 7};
  const auto polylines = DecimateMinMax(x, y, 0.0, 7.0, 1000);
  ASSERT_EQ(polylines.size(), 3u);
  EXPECT_THAT(polylines[0], ::testing::ElementsAre(0u, 1u));
  EXPECT_THAT(polylines[1], ::testing::ElementsAre(3u, 4u));
  EXPECT_THAT(polylines[2], ::testing::ElementsAre(7u));
}

TEST(DecimateTest, RejectsBadArguments) {
  const std::vector<double> a = {0, 1}, b = {0};
  EXPECT_THROW(DecimateMinMax(a, b, 0.0, 1.0, 10), std::invalid_argument);
  EXPECT_THROW(DecimateMinMax(a, a, 0.0, 1.0, 0), std::invalid_argument);
  EXPECT_THROW(DecimateMinMax(a, a, 1.0, 1.0, 10), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// SVG charts

struct SampleData {
  std::vector<double> t, y1, y2;
  SampleData() {
    for (int i = 0; i <= 2000; ++i) {
      const double ti = 0.001 * i;
      t.push_back(ti);
      y1.push_back(10.0 * std::exp(-ti) * std::sin(12.0 * ti));
      y2.push_back(5.0 * std::cos(6.0 * ti));
    }
  }
  ChartSpec Spec() const {
    ChartSpec spec;
    spec.title = "Position";
    spec.x_axis = {"t", "s", {}, {}};
    spec.y_axis = {"y", "mm", {}, {}};
    spec.series = {{"measured y", t, y1, {}, {}}, {"reference y_d", t, y2, {}, {}}};
    spec.markers = {{0.5, "switch to force"}, {1.5, "switch to position"}};
    spec.spans = {{0.8, 1.1, "dead zone"}};
    return spec;
  }
};

TEST(SvgTest, IsValidXmlWithUnitsLegendAndAnnotations) {
  const SampleData data;
  const std::string svg = RenderSvg(data.Spec());
  const CommandResult lint = XmlLint(svg);
  EXPECT_EQ(lint.exit_code, 0) << lint.output;
  EXPECT_EQ(lint.output, "");
  EXPECT_THAT(svg, ::testing::StartsWith("<svg xmlns=\"http://www.w3.org/2000/svg\""));
  EXPECT_THAT(svg, HasSubstr("viewBox=\"0 0 860 380\""));
  EXPECT_THAT(svg, HasSubstr(">t [s]</text>"));
  EXPECT_THAT(svg, HasSubstr(">y [mm]</text>"));
  EXPECT_THAT(svg, HasSubstr(">measured y</text>"));
  EXPECT_THAT(svg, HasSubstr(">reference y_d</text>"));
  EXPECT_THAT(svg, HasSubstr(">switch to force</text>"));
  EXPECT_THAT(svg, HasSubstr(">switch to position</text>"));
  EXPECT_THAT(svg, HasSubstr(">dead zone</text>"));
  EXPECT_THAT(svg, HasSubstr(">Position</text>"));
  // Ticks 0 ... 2 s with step 0.2 s, labelled with one decimal.
  EXPECT_THAT(svg, HasSubstr(">0.0</text>"));
  EXPECT_THAT(svg, HasSubstr(">2.0</text>"));
  EXPECT_EQ(SeriesPaths(svg).size(), 2u);
  // Self-contained: no scripts, links or external references.
  EXPECT_THAT(svg, Not(HasSubstr("<script")));
  EXPECT_THAT(svg, Not(HasSubstr("href")));
  EXPECT_THAT(svg, Not(HasSubstr("url(")));
}

TEST(SvgTest, TickLabelsDoNotOverlap) {
  // Long labels on a narrow chart: the x step must grow until the labels fit.
  std::vector<double> x = {123400.0, 123460.5}, y = {0.0, 1.0};
  for (const int width : {240, 400, 860, 1600}) {
    ChartSpec spec;
    spec.x_axis = {"n", "", {}, {}};
    spec.series = {{"a", x, y, {}, {}}};
    spec.width_px = width;
    const std::string svg = RenderSvg(spec);
    const std::size_t group = svg.find("<g class=\"ticks\"");
    ASSERT_NE(group, std::string::npos);
    const std::size_t group_end = svg.find("</g>", group);
    std::vector<std::pair<double, std::string>> labels;  // x tick labels: (centre x, text)
    const std::string tag = "<text x=\"";
    for (std::size_t at = svg.find(tag, group); at < group_end; at = svg.find(tag, at + 1)) {
      const std::size_t close = svg.find('>', at);
      if (svg.substr(at, close - at).find("text-anchor=\"middle\"") == std::string::npos) {
        continue;  // a y tick label
      }
      const std::size_t end = svg.find("</text>", close);
      labels.emplace_back(std::stod(svg.substr(at + tag.size())),
                          svg.substr(close + 1, end - close - 1));
    }
    ASSERT_GE(labels.size(), 2u) << width;
    for (std::size_t k = 1; k < labels.size(); ++k) {
      // 0.62 em per glyph is the layout's (generous) estimate; require a gap beyond it.
      const double half_widths =
          0.5 * 12.0 * 0.62 *
          static_cast<double>(labels[k].second.size() + labels[k - 1].second.size());
      EXPECT_GT(labels[k].first - labels[k - 1].first, half_widths + 8.0)
          << "width " << width << ": '" << labels[k - 1].second << "' vs '" << labels[k].second
          << "'";
    }
    // The last label stays inside the chart.
    const auto& last = labels.back();
    EXPECT_LE(last.first + 0.5 * 12.0 * 0.62 * static_cast<double>(last.second.size()), width);
  }
}

TEST(SvgTest, AnnotationLabelsNeverOverlap) {
  const SampleData data;
  ChartSpec spec = data.Spec();
  spec.markers = {{0.50, "switch A"},
                  {0.51, "switch B"},
                  {0.52, "switch C"},
                  {0.53, "switch D"},
                  {0.54, "switch E"}};
  spec.spans = {{0.45, 0.7, "dead zone"}};
  const std::string svg = RenderSvg(spec);
  const std::size_t group = svg.find("<g class=\"annotations\"");
  ASSERT_NE(group, std::string::npos);
  const std::size_t group_end = svg.find("</g>", group);
  struct Box {
    double y, left, right;
  };
  std::vector<Box> boxes;
  std::size_t drawn = 0;
  const std::string tag = "<text x=\"";
  for (std::size_t at = svg.find(tag, group); at < group_end; at = svg.find(tag, at + 1)) {
    const std::size_t close = svg.find('>', at);
    const std::string attributes = svg.substr(at, close - at);
    if (attributes.find("class=\"note\"") != std::string::npos) continue;
    const double x = std::stod(svg.substr(at + tag.size()));
    const double y = std::stod(svg.substr(svg.find("y=\"", at) + 3));
    const std::size_t end = svg.find("</text>", close);
    const double w = 11.0 * 0.62 * static_cast<double>(end - close - 1);  // layout's estimate
    const bool end_anchor = attributes.find("text-anchor=\"end\"") != std::string::npos;
    boxes.push_back({y, end_anchor ? x - w : x, end_anchor ? x : x + w});
    ++drawn;
  }
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    for (std::size_t j = i + 1; j < boxes.size(); ++j) {
      if (boxes[i].y != boxes[j].y) continue;  // different lanes
      EXPECT_TRUE(boxes[i].right <= boxes[j].left || boxes[j].right <= boxes[i].left)
          << "labels " << i << " and " << j << " overlap in lane y=" << boxes[i].y;
    }
  }
  EXPECT_GE(drawn, 3u);
  const std::size_t hidden = 6 - drawn;
  ASSERT_GT(hidden, 0u);
  EXPECT_THAT(svg, HasSubstr(">" + std::to_string(hidden) + " labels hidden (overlap)</text>"));
  // Every label is still available as the tooltip of its marker or span.
  for (const char* label :
       {"switch A", "switch B", "switch C", "switch D", "switch E", "dead zone"}) {
    EXPECT_THAT(svg, HasSubstr(std::string("<title>") + label + "</title>"));
  }
  EXPECT_EQ(XmlLint(svg).exit_code, 0);
}

TEST(SvgTest, LongTitlesWrapInsideTheChart) {
  const SampleData data;
  ChartSpec spec = data.Spec();
  spec.width_px = 400;
  spec.title = "A rather long chart title that cannot fit on one line of a 400 px chart at all";
  const std::string svg = RenderSvg(spec);
  const std::size_t lines = Count(svg, "<text class=\"title\"");
  EXPECT_GE(lines, 2u);
  EXPECT_LE(lines, 3u);                                              // kTitleLines
  EXPECT_THAT(svg, HasSubstr("<title>" + spec.title + "</title>"));  // the full text is kept
  spec.title = std::string(200, 'W');  // one unbreakable word: cut with an ellipsis
  EXPECT_THAT(RenderSvg(spec), HasSubstr("W\u2026</text>"));
}

TEST(SvgTest, PeaksSurviveDecimationAndFilesStaySmall) {
  constexpr std::size_t kN = 100000;
  std::vector<double> x(kN), y(kN, 0.0);
  for (std::size_t i = 0; i < kN; ++i) x[i] = static_cast<double>(i) * 1e-5;
  y[54321] = 1.0;  // one-sample spike
  ChartSpec spec;
  spec.x_axis = {"t", "s", {}, {}};
  spec.y_axis = {"F", "N", {}, {}};
  spec.series = {{"spike", x, y, {}, {}}};
  const std::string svg = RenderSvg(spec);
  const auto paths = SeriesPaths(svg);
  ASSERT_EQ(paths.size(), 1u);
  const auto points = PathPoints(paths[0]);
  std::set<double> distinct_y;
  for (const auto& p : points) distinct_y.insert(p.second);
  EXPECT_EQ(distinct_y.size(), 2u) << "the spike (and the baseline) must both be drawn";
  EXPECT_LE(points.size(), 4u * (static_cast<std::size_t>(spec.width_px) + 2));
  EXPECT_LT(svg.size(), 40000u);
  EXPECT_EQ(XmlLint(svg).exit_code, 0);
}

TEST(SvgTest, NanAndInfPointsAreSkipped) {
  std::vector<double> x = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  std::vector<double> y = {0, 1, kNaN, 3, 4, kInf, 6, -kInf, 8};
  ChartSpec spec;
  spec.x_axis = {"t", "s", {}, {}};
  spec.y_axis = {"v", "m/s", {}, {}};
  spec.series = {{"gappy", x, y, {}, {}}};
  const std::string svg = RenderSvg(spec);
  EXPECT_EQ(XmlLint(svg).exit_code, 0);
  std::string lower = svg;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  EXPECT_THAT(lower, Not(HasSubstr("nan")));
  EXPECT_THAT(lower, Not(HasSubstr("inf")));
  const auto paths = SeriesPaths(svg);
  ASSERT_EQ(paths.size(), 1u);
  EXPECT_EQ(Count(paths[0], "M"), 4u);  // {0,1} {3,4} {6} {8}
  EXPECT_EQ(PathPoints(paths[0]).size(), 6u);
  // The y range ignores the infinities: ticks 0 ... 8.
  EXPECT_THAT(svg, HasSubstr(">8</text>"));
}

TEST(SvgTest, DegenerateInputsRenderValidSvg) {
  const std::vector<double> empty;
  const std::vector<double> one_x = {1.5}, one_y = {-2.0};
  const std::vector<double> flat_x = {0, 1, 2}, flat_y = {3.0, 3.0, 3.0};
  const std::vector<double> nan_x = {0, 1}, nan_y = {kNaN, kNaN};
  const std::vector<double> zero_y = {0.0, 0.0, 0.0};
  std::vector<ChartSpec> specs(6);
  specs[0].series = {};                                   // nothing at all
  specs[1].series = {{"empty", empty, empty, {}, {}}};    // an empty series
  specs[2].series = {{"single", one_x, one_y, {}, {}}};   // a single point
  specs[3].series = {{"flat", flat_x, flat_y, {}, {}}};   // constant y
  specs[4].series = {{"all nan", nan_x, nan_y, {}, {}}};  // nothing plottable
  specs[5].series = {{"zeros", flat_x, zero_y, {}, {}}};  // constant zero
  specs[5].markers = {{-100.0, "outside"}};               // marker outside the range
  specs[5].spans = {{50.0, 60.0, "outside too"}};
  for (std::size_t i = 0; i < specs.size(); ++i) {
    std::string svg;
    ASSERT_NO_THROW(svg = RenderSvg(specs[i])) << i;
    const CommandResult lint = XmlLint(svg);
    EXPECT_EQ(lint.exit_code, 0) << i << "\n" << lint.output;
    EXPECT_EQ(lint.output, "") << i;
  }
  EXPECT_THAT(RenderSvg(specs[2]), HasSubstr("h0\""));  // the lone point is drawn as a dot
  EXPECT_THAT(RenderSvg(specs[5]), Not(HasSubstr(">outside")));
}

TEST(SvgTest, EscapesText) {
  const SampleData data;
  ChartSpec spec = data.Spec();
  spec.title = "a<&>\"'b";
  spec.series[0].name = "bad utf-8 \xC3\x28 and ctrl \x01";
  spec.markers[0].label = "</text><script>";
  const std::string svg = RenderSvg(spec);
  EXPECT_THAT(svg, HasSubstr("a&lt;&amp;&gt;&quot;&#39;b"));
  EXPECT_THAT(svg, Not(HasSubstr("a<&>")));
  EXPECT_THAT(svg, Not(HasSubstr("<script>")));
  EXPECT_THAT(svg, HasSubstr("&lt;/text&gt;&lt;script&gt;"));
  const CommandResult lint = XmlLint(svg);
  EXPECT_EQ(lint.exit_code, 0) << lint.output;
  EXPECT_EQ(lint.output, "");
  EXPECT_EQ(EscapeXml("<&>\"'"), "&lt;&amp;&gt;&quot;&#39;");
  EXPECT_EQ(EscapeXml("\xC3\xA9t\xC3\xA9"), "\xC3\xA9t\xC3\xA9");  // valid UTF-8 untouched
  EXPECT_EQ(EscapeXml("\xFF"), "\xEF\xBF\xBD");
}

TEST(SvgTest, OutputIsByteIdentical) {
  const SampleData data;
  const std::string first = RenderSvg(data.Spec());
  const SampleData copy;  // same values, different buffers
  EXPECT_EQ(first, RenderSvg(copy.Spec()));
  EXPECT_EQ(first, RenderSvg(data.Spec()));
}

/// A C++ locale writing "1.234,5": what a German user's global locale does to iostreams.
struct CommaNumpunct : std::numpunct<char> {
  char do_decimal_point() const override { return ','; }
  char do_thousands_sep() const override { return '.'; }
  std::string do_grouping() const override { return "\3"; }
};

TEST(SvgTest, OutputDoesNotDependOnTheGlobalLocale) {
  const SampleData data;
  const std::string classic = RenderSvg(data.Spec());
  const std::string classic_html = testing::SampleReportHtml();
  const std::locale previous =
      std::locale::global(std::locale(std::locale::classic(), new CommaNumpunct));
  std::ostringstream probe;
  probe << 1234.5;
  const std::string probe_text = probe.str();
  const std::string localized = RenderSvg(data.Spec());
  const std::string localized_html = testing::SampleReportHtml();
  std::locale::global(previous);
  ASSERT_EQ(probe_text, "1.234,5");  // the locale is really in effect for iostreams
  EXPECT_EQ(classic, localized);
  EXPECT_EQ(classic_html, localized_html);
}

TEST(SvgTest, PaletteAndStyles) {
  EXPECT_EQ(PaletteStyle(0).colour, "#0072b2");
  EXPECT_EQ(PaletteStyle(0).dash, Dash::kSolid);
  EXPECT_EQ(PaletteStyle(kPaletteSize).colour, PaletteStyle(0).colour);
  EXPECT_EQ(PaletteStyle(kPaletteSize).dash, Dash::kDashed);
  std::vector<double> x = {0, 1}, y = {0, 1};
  ChartSpec spec;
  spec.series = {{"a", x, y, {}, {}}, {"b", x, y, 4, Dash::kDotted}};
  const std::string svg = RenderSvg(spec);
  EXPECT_THAT(svg, HasSubstr("stroke=\"#0072b2\""));
  EXPECT_THAT(svg, HasSubstr("stroke=\"#e69f00\" stroke-dasharray=\"1.5 3\""));
}

TEST(SvgTest, InvalidSpecsThrowNamingTheField) {
  const SampleData data;
  const auto message = [](const ChartSpec& spec) {
    try {
      RenderSvg(spec);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  ChartSpec spec = data.Spec();
  spec.series[1].y = std::span<const double>(data.y2).first(10);
  EXPECT_THAT(message(spec), HasSubstr("ChartSpec 'Position': series[1] 'reference y_d' has 2001 "
                                       "x values but 10 y values"));
  spec = data.Spec();
  spec.width_px = 10;
  EXPECT_THAT(message(spec), HasSubstr("width_px = 10"));
  spec = data.Spec();
  spec.x_axis.min = 2.0;
  spec.x_axis.max = 1.0;
  EXPECT_THAT(message(spec), HasSubstr("x_axis range"));
  spec = data.Spec();
  spec.y_axis.max = kNaN;
  EXPECT_THAT(message(spec), HasSubstr("y_axis.max = nan"));
  spec = data.Spec();
  spec.markers[1].x = kInf;
  EXPECT_THAT(message(spec), HasSubstr("markers[1].x = inf"));
  spec = data.Spec();
  spec.spans[0].x_end = 0.0;
  EXPECT_THAT(message(spec), HasSubstr("spans[0].x_end"));
}

TEST(SvgTest, FixedRangesAreUsed) {
  const SampleData data;
  ChartSpec spec = data.Spec();
  spec.x_axis.min = 0.5;
  spec.x_axis.max = 1.0;
  spec.y_axis.min = -20.0;
  spec.y_axis.max = 20.0;
  const std::string svg = RenderSvg(spec);
  EXPECT_THAT(svg, HasSubstr(">0.50</text>"));  // step 0.05 on a 0.5 s wide axis
  EXPECT_THAT(svg, HasSubstr(">1.00</text>"));
  EXPECT_THAT(svg, HasSubstr(">-20</text>"));
  EXPECT_THAT(svg, HasSubstr(">20</text>"));
  EXPECT_THAT(svg, Not(HasSubstr(">switch to position</text>")));  // marker at 1.5: outside
  EXPECT_THAT(svg, HasSubstr("overflow=\"hidden\""));  // lines are clipped to the plot area
}

// ---------------------------------------------------------------------------------------------
// HTML

/// Problems reported by `xmllint --html --noout` other than libxml2 2.9's "Tag X invalid" for
/// the SVG element names (its HTML parser knows HTML4 only; inline SVG is HTML5).
std::vector<std::string> HtmlLintProblems(const std::string& html, int* exit_code) {
  const CommandResult lint = XmlLint(html, "--html");
  *exit_code = lint.exit_code;
  return report::testing::HtmlLintProblems(lint.output);
}

TEST(HtmlTest, EscapeHtml) {
  EXPECT_EQ(EscapeHtml("<&>\"'"), "&lt;&amp;&gt;&quot;&#39;");
  EXPECT_EQ(EscapeHtml("plain"), "plain");
}

TEST(HtmlTest, ReportWithTwoChartsAndATablePassesXmllint) {
  const std::string html = testing::SampleReportHtml();
  // Strict: the whole page, inline SVGs included, is well-formed XML.
  const CommandResult xml = XmlLint(html);
  EXPECT_EQ(xml.exit_code, 0) << xml.output;
  EXPECT_EQ(xml.output, "");
  // HTML parser: nothing but the (expected) HTML4-unknown SVG element names.
  int exit_code = -1;
  EXPECT_THAT(HtmlLintProblems(html, &exit_code), ::testing::IsEmpty());
  EXPECT_EQ(exit_code, 0);
  EXPECT_EQ(Count(html, "<svg xmlns"), 2u);
  EXPECT_EQ(Count(html, "<table class=\"data\">"), 1u);  // the criteria table
  EXPECT_EQ(Count(html, "<table>"), 1u);                 // the summary box's items

  // The check has teeth: broken markup is reported.
  std::string broken = html;
  broken.insert(broken.find("<h2>"), "<p>a < b & c</p><p><b>unclosed</p>&nosuchentity;");
  EXPECT_THAT(HtmlLintProblems(broken, &exit_code), Not(::testing::IsEmpty()));
  EXPECT_NE(XmlLint(broken).exit_code, 0);
}

TEST(HtmlTest, StructureStylesheetAndSelfContainment) {
  const std::string html = testing::SampleReportHtml();
  EXPECT_THAT(html, ::testing::StartsWith("<!DOCTYPE html>\n<html lang=\"en\">"));
  EXPECT_THAT(html, HasSubstr("<title>Commissioning report: rig A &lt;test&gt;</title>"));
  EXPECT_THAT(html, HasSubstr("<div class=\"section\" id=\"overview\">\n<h2>Overview</h2>"));
  EXPECT_THAT(html, HasSubstr("<h3 id=\"position-chart\">Position and reference</h3>"));
  EXPECT_THAT(html, HasSubstr("<a href=\"#force\">Force regulation</a>"));
  EXPECT_THAT(html, HasSubstr("<td class=\"pass\">PASS</td>"));
  EXPECT_THAT(html, HasSubstr("<td class=\"fail\">FAIL</td>"));
  EXPECT_THAT(html, HasSubstr("<td class=\"num\">0.21</td>"));
  EXPECT_THAT(html, HasSubstr("<th scope=\"col\">criterion</th>"));
  EXPECT_THAT(html, HasSubstr("<div class=\"summary fail\">"));
  EXPECT_THAT(html, HasSubstr("<pre>supervisor log\n t=0.620 s  position -&gt; force"));
  EXPECT_THAT(html, HasSubstr("Values &amp; limits"));
  EXPECT_THAT(html, HasSubstr("<p class=\"caption\">Figure 2: contact force.</p>"));
  // One stylesheet, printable.
  EXPECT_EQ(Count(html, "<style>"), 1u);
  EXPECT_THAT(html, HasSubstr("@media print{"));
  EXPECT_THAT(html, HasSubstr("div.section{break-before:page"));
  EXPECT_THAT(html, HasSubstr("div.figure svg{display:block;max-width:100%"));
  // Self-contained: no scripts, no external resources, a CSP that forbids them.
  EXPECT_THAT(html, Not(HasSubstr("<script")));
  EXPECT_THAT(html, Not(HasSubstr("<link")));
  EXPECT_THAT(html, Not(HasSubstr("src=")));
  EXPECT_THAT(html, Not(HasSubstr("@import")));
  EXPECT_THAT(html, Not(HasSubstr("@font-face")));
  EXPECT_THAT(html, Not(HasSubstr("url(")));
  EXPECT_EQ(Count(html, "http"),
            Count(html, "xmlns=\"http://www.w3.org/2000/svg\"") + Count(html, "http-equiv"));
  EXPECT_THAT(html, HasSubstr("Content-Security-Policy\" content=\"default-src &#39;none&#39;"));
}

TEST(HtmlTest, RenderIsDeterministic) {
  EXPECT_EQ(testing::SampleReportHtml(), testing::SampleReportHtml());
}

TEST(HtmlTest, ErrorsNameTheOffendingField) {
  HtmlDocument doc("t");
  try {
    doc.AddSection("1st", "First");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("Section 'First': id '1st' must be"));
  }
  Section& a = doc.AddSection("a", "A");
  EXPECT_THROW(a.AddHeading("has space", "x"), std::invalid_argument);
  try {
    a.AddTable({"limits", {"x", "y"}, {{"1", "2"}, {"3"}}});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("table 'limits': rows[1] has 1 cells, header has 2"));
  }
  EXPECT_THROW(a.AddSvg("<p>not svg</p>"), std::invalid_argument);
  a.AddHeading("b", "Sub");
  doc.AddSection("b", "B");
  try {
    (void)doc.Render();
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("id 'b' is used twice (again in section 'B')"));
  }
}

}  // namespace
}  // namespace bumpless::report
