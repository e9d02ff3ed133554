// The commissioning report: one data structure (ReportData) built from a CommissionRecord (the
// library's CommissionRun with the command's options and inputs), and two
// pure renderers of it, report.html and report.json, plus run.csv (commission.h, issue 7).
//
// Every number of the report is a ReportValue built once by ReportNumber (rounded to
// kReportDigits significant digits); the HTML shows it with FormatReportValue (the shortest
// text that reads back to the same double) and the JSON holds the same double, so a number in
// the HTML parses to exactly the number in the JSON. Charts are drawn from the run's time series.
//
// report.json (keys in this order; "sections" in the order of the HTML):
//   { "report": "bumpless commissioning report", "verdict": "PASS" | "FAIL",
//     "failed_step": null | "identify" | ...,
//     "provenance": { "bumpless_version", "git_commit", "command", "timestamp"?, ... },
//     "sections": { "<id>": { "heading", "status", "message", "facts": { key: value },
//                             "tables": { key: [ { column key: value, ... }, ... ] } } } }
// Section ids: summary, bench, identification, tuning, verification, program, policies,
// provenance. Units are in the keys (peak_force_deviation_N, t_s, position_error_mm) or in a
// "unit" column. Non-finite numbers are null (HTML "n/a").
//
// report.html: the report kit's HtmlDocument (html.h): title, provenance lines, table of
// contents, one section per id above; inline SVG charts (svg_plot.h): identification (measured
// vs fitted position and force, their residuals) and the program (position, force, velocity,
// acceleration with their references, switching instants as markers, dead zones shaded), and
// the policy comparison's switch zooms (issue 14): per switch, both directions, F - F_expected,
// v and a against t - t_s, one control-sample trace per policy from the comparison's own runs
// (PolicyRun::traces, switch_trace.h), each with a dotted level at the sub-step peak the tables
// report; their numbers are the policies section's table switch_zooms.
//
// Deterministic: no clock, no environment; the same run gives the same bytes. A timestamp
// appears only when the user gave one (CommissionOptions::timestamp).
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "bumpless/app/commission.h"

namespace bumpless::app {

/// Significant digits of every number in the report.
inline constexpr int kReportDigits = 6;

/// Absent (null / "n/a"), a number, an integer, text, or yes/no.
using ReportValue = std::variant<std::monostate, double, std::int64_t, std::string, bool>;

/// `x` rounded to kReportDigits significant digits; monostate when not finite.
ReportValue ReportNumber(double x);

/// The text of a value in the HTML: numbers as the shortest decimal that reads back to the
/// same double ("2498.73", "1.23457e-05"), integers in decimal, "yes"/"no", "n/a".
std::string FormatReportValue(const ReportValue& v);

struct ReportColumn {
  std::string key;      // JSON member, with the unit when it has one: "peak_force_deviation_N"
  std::string heading;  // HTML header, with the unit: "peak |F - F_exp| [N]"
};

struct ReportTable {
  std::string key;      // JSON member of the section's "tables"
  std::string caption;  // HTML caption
  std::vector<ReportColumn> columns;
  std::vector<std::vector<ReportValue>> rows;  // each of columns.size() values
};

struct ReportFact {
  std::string key;    // JSON member of the section's "facts"
  std::string label;  // HTML label, with the unit
  ReportValue value;
};

struct ReportSection {
  std::string id;  // HTML id and JSON key
  std::string heading;
  std::string status;   // "done", "failed", "not run", or "" (no step behind the section)
  std::string message;  // the step's message
  std::vector<ReportFact> facts;
  std::vector<ReportTable> tables;
};

struct ReportData {
  std::string title;
  std::string verdict;                 // "PASS" or "FAIL"
  std::string failed_step;             // empty: none
  std::vector<ReportFact> provenance;  // also the lines under the HTML title
  std::vector<ReportSection> sections;
};

/// The report's content. `command` is the command line as given (for the provenance).
ReportData BuildReportData(const CommissionRecord& record, const std::string& command);

/// report.json (indented by 2, ending with a newline).
std::string RenderReportJson(const ReportData& data);

/// report.html: `data` plus the charts drawn from `run`.
/// @throws what the report kit throws (a bug: invalid ids or chart specs).
std::string RenderReportHtml(const ReportData& data, const CommissionRecord& record);

/// run.csv: the simulated program's time series (csv.h format); only the header row when the
/// program was not simulated.
std::string FormatRunCsv(const commissioning::CommissionRun& run);

}  // namespace bumpless::app
