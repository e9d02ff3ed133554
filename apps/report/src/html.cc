#include "bumpless/report/html.h"

#include <set>
#include <stdexcept>

#include "bumpless/report/escape.h"

namespace bumpless::report {
namespace {

constexpr std::string_view kStyle = R"css(
*{box-sizing:border-box}
html{background:#ffffff;color:#1a1a1a}
body{margin:0 auto;max-width:1100px;padding:20px 28px 40px;font-family:"DejaVu Sans","Helvetica Neue",Arial,sans-serif;font-size:15px;line-height:1.45}
h1{font-size:26px;margin:0 0 10px}
h2{font-size:20px;margin:34px 0 10px;padding-bottom:4px;border-bottom:2px solid #c8ccd2}
h3{font-size:16px;margin:22px 0 8px}
p{margin:8px 0;max-width:80ch}
a{color:#0b5cad}
table{border-collapse:collapse}
th,td{text-align:left;vertical-align:top}
table.data{margin:10px 0 16px;font-size:14px}
table.data caption{caption-side:top;text-align:left;font-weight:bold;padding:0 0 4px}
table.data th,table.data td{border:1px solid #b9bec6;padding:3px 9px}
table.data th{background:#e9edf2}
table.data tbody tr:nth-child(even) td{background:#f6f7f9}
table.data td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
table.data tbody tr td.pass{background:#dff3e0;color:#14532d;font-weight:bold}
table.data tbody tr td.fail{background:#fbe0df;color:#7f1d1d;font-weight:bold}
table.data tbody tr td.warn{background:#fff2cc;color:#6b4500;font-weight:bold}
table.meta{font-size:13px;margin:0 0 8px}
table.meta th{padding:1px 12px 1px 0;font-weight:normal;color:#555555}
table.meta td{padding:1px 0;font-family:"DejaVu Sans Mono",Menlo,Consolas,monospace;font-size:12px}
div.toc{margin:14px 0 6px;padding:8px 14px;border:1px solid #d5d9de;background:#f8f9fa;max-width:560px}
div.toc p{margin:0;font-weight:bold}
div.toc ol{margin:4px 0 0;padding-left:22px}
div.summary{margin:12px 0;padding:8px 14px;border:1px solid #9aa0a6;border-left:8px solid #9aa0a6;background:#f8f9fa;max-width:760px}
div.summary.pass{border-color:#2e7d32}
div.summary.fail{border-color:#c62828}
div.summary.warn{border-color:#b7791f}
div.summary p.summary-title{margin:0 0 4px;font-weight:bold;font-size:16px}
div.summary table{margin:0;font-size:14px}
div.summary th,div.summary td{padding:1px 14px 1px 0}
div.summary th{font-weight:normal;color:#444444}
div.figure{margin:14px 0 18px}
div.figure svg{display:block;max-width:100%;height:auto}
p.caption{font-size:13px;color:#444444;margin:4px 0 0}
pre{background:#f5f6f7;border:1px solid #d5d9de;padding:8px 10px;font-family:"DejaVu Sans Mono",Menlo,Consolas,monospace;font-size:12px;line-height:1.35;white-space:pre-wrap;overflow-wrap:anywhere}
@media print{
@page{size:A4;margin:14mm 12mm}
html,body{background:#ffffff}
body{max-width:none;padding:0;font-size:10.5pt}
div.section{break-before:page;page-break-before:always}
h2,h3{break-after:avoid;page-break-after:avoid}
div.figure,table.data,div.summary,pre{break-inside:avoid;page-break-inside:avoid}
div.figure svg{max-width:100%;height:auto}
a{color:inherit;text-decoration:none}
*{-webkit-print-color-adjust:exact;print-color-adjust:exact}
}
)css";

/// Content-Security-Policy: nothing may load or run except the inline stylesheet and data:
/// images; a violation is refused and logged by the browser.
constexpr std::string_view kContentSecurityPolicy =
    "default-src 'none'; style-src 'unsafe-inline'; img-src data:; base-uri 'none'; "
    "form-action 'none'";

std::string_view ClassName(CellClass cls) {
  switch (cls) {
    case CellClass::kNone:
      return "";
    case CellClass::kPass:
      return "pass";
    case CellClass::kFail:
      return "fail";
    case CellClass::kWarn:
      return "warn";
    case CellClass::kNumber:
      return "num";
  }
  return "";
}

void ValidateId(std::string_view id, std::string_view what) {
  const auto is_letter = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); };
  const auto is_digit = [](char c) { return c >= '0' && c <= '9'; };
  bool ok = !id.empty() && is_letter(id.front());
  for (const char c : id) ok = ok && (is_letter(c) || is_digit(c) || c == '-' || c == '_');
  if (!ok) {
    throw std::invalid_argument(std::string(what) + " id '" + std::string(id) +
                                "' must be an ASCII letter followed by letters, digits, '-' "
                                "or '_'");
  }
}

void RenderTable(std::string& out, const Table& table) {
  out += "<table class=\"data\">\n";
  if (!table.caption.empty()) out += "<caption>" + EscapeHtml(table.caption) + "</caption>\n";
  out += "<thead><tr>";
  for (const std::string& heading : table.header) {
    out += "<th scope=\"col\">" + EscapeHtml(heading) + "</th>";
  }
  out += "</tr></thead>\n<tbody>\n";
  for (const auto& row : table.rows) {
    out += "<tr>";
    for (const Cell& cell : row) {
      const std::string_view cls = ClassName(cell.cls);
      if (cls.empty()) {
        out += "<td>";
      } else {
        out += "<td class=\"";
        out += cls;
        out += "\">";
      }
      out += EscapeHtml(cell.text) + "</td>";
    }
    out += "</tr>\n";
  }
  out += "</tbody>\n</table>\n";
}

void RenderSummary(std::string& out, const SummaryBox& box) {
  const std::string_view cls = ClassName(box.status);
  out += "<div class=\"summary";
  if (!cls.empty()) {
    out += ' ';
    out += cls;
  }
  out += "\">\n";
  if (!box.title.empty()) {
    out += "<p class=\"summary-title\">" + EscapeHtml(box.title) + "</p>\n";
  }
  if (!box.items.empty()) {
    out += "<table>\n<tbody>\n";
    for (const auto& [key, value] : box.items) {
      out += "<tr><th scope=\"row\">" + EscapeHtml(key) + "</th><td>" + EscapeHtml(value) +
             "</td></tr>\n";
    }
    out += "</tbody>\n</table>\n";
  }
  out += "</div>\n";
}

}  // namespace

std::string EscapeHtml(std::string_view text) {
  return EscapeXml(text);
}

Section::Section(std::string id, std::string heading)
    : id_(std::move(id)), heading_(std::move(heading)) {
  ValidateId(id_, "Section '" + heading_ + "':");
}

Section& Section::AddHeading(std::string id, std::string text) {
  ValidateId(id, "Section '" + heading_ + "': heading '" + text + "':");
  blocks_.emplace_back(Heading{std::move(id), std::move(text)});
  return *this;
}

Section& Section::AddParagraph(std::string text) {
  blocks_.emplace_back(Paragraph{std::move(text)});
  return *this;
}

Section& Section::AddTable(Table table) {
  const std::string name = "Section '" + heading_ + "': table '" + table.caption + "'";
  if (table.header.empty()) throw std::invalid_argument(name + ": header is empty");
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    if (table.rows[r].size() != table.header.size()) {
      throw std::invalid_argument(name + ": rows[" + std::to_string(r) + "] has " +
                                  std::to_string(table.rows[r].size()) + " cells, header has " +
                                  std::to_string(table.header.size()));
    }
  }
  blocks_.emplace_back(std::move(table));
  return *this;
}

Section& Section::AddSummary(SummaryBox box) {
  blocks_.emplace_back(std::move(box));
  return *this;
}

Section& Section::AddChart(const ChartSpec& chart, std::string caption) {
  return AddSvg(RenderSvg(chart), std::move(caption));
}

Section& Section::AddSvg(std::string svg, std::string caption) {
  std::string_view trimmed = svg;
  while (!trimmed.empty() && (trimmed.back() == '\n' || trimmed.back() == ' ')) {
    trimmed.remove_suffix(1);
  }
  if (!trimmed.starts_with("<svg") || !trimmed.ends_with("</svg>")) {
    throw std::invalid_argument("Section '" + heading_ + "': figure '" + caption +
                                "': SVG markup must start with <svg and end with </svg>");
  }
  blocks_.emplace_back(Figure{std::move(svg), std::move(caption)});
  return *this;
}

Section& Section::AddPre(std::string text) {
  blocks_.emplace_back(Pre{std::move(text)});
  return *this;
}

HtmlDocument::HtmlDocument(std::string title) : title_(std::move(title)) {}

void HtmlDocument::AddMeta(std::string key, std::string value) {
  meta_.emplace_back(std::move(key), std::move(value));
}

Section& HtmlDocument::AddSection(std::string id, std::string heading) {
  return sections_.emplace_back(std::move(id), std::move(heading));
}

std::string HtmlDocument::Render() const {
  std::set<std::string> ids;
  const auto claim = [&](const std::string& id, const Section& section) {
    if (!ids.insert(id).second) {
      throw std::invalid_argument("HtmlDocument '" + title_ + "': id '" + id +
                                  "' is used twice (again in section '" + section.heading() + "')");
    }
  };
  for (const Section& section : sections_) {
    claim(section.id_, section);
    for (const Section::Block& block : section.blocks_) {
      if (const auto* heading = std::get_if<Section::Heading>(&block)) claim(heading->id, section);
    }
  }

  std::string out;
  out += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n";
  out += "<meta http-equiv=\"Content-Security-Policy\" content=\"" +
         EscapeHtml(kContentSecurityPolicy) + "\"/>\n";
  out += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"/>\n";
  out += "<title>" + EscapeHtml(title_) + "</title>\n<style>";
  out += kStyle;
  out += "</style>\n</head>\n<body>\n";
  out += "<h1>" + EscapeHtml(title_) + "</h1>\n";
  if (!meta_.empty()) {
    out += "<table class=\"meta\">\n<tbody>\n";
    for (const auto& [key, value] : meta_) {
      out += "<tr><th scope=\"row\">" + EscapeHtml(key) + "</th><td>" + EscapeHtml(value) +
             "</td></tr>\n";
    }
    out += "</tbody>\n</table>\n";
  }
  if (sections_.size() >= 2) {
    out += "<div class=\"toc\">\n<p>Contents</p>\n<ol>\n";
    for (const Section& section : sections_) {
      out += "<li><a href=\"#" + section.id_ + "\">" + EscapeHtml(section.heading_) + "</a></li>\n";
    }
    out += "</ol>\n</div>\n";
  }
  for (const Section& section : sections_) {
    out += "<div class=\"section\" id=\"" + section.id_ + "\">\n<h2>" +
           EscapeHtml(section.heading_) + "</h2>\n";
    for (const Section::Block& block : section.blocks_) {
      if (const auto* heading = std::get_if<Section::Heading>(&block)) {
        out += "<h3 id=\"" + heading->id + "\">" + EscapeHtml(heading->text) + "</h3>\n";
      } else if (const auto* paragraph = std::get_if<Section::Paragraph>(&block)) {
        out += "<p>" + EscapeHtml(paragraph->text) + "</p>\n";
      } else if (const auto* table = std::get_if<Table>(&block)) {
        RenderTable(out, *table);
      } else if (const auto* box = std::get_if<SummaryBox>(&block)) {
        RenderSummary(out, *box);
      } else if (const auto* figure = std::get_if<Section::Figure>(&block)) {
        out += "<div class=\"figure\">\n" + figure->svg;
        if (!figure->svg.ends_with('\n')) out += "\n";
        if (!figure->caption.empty()) {
          out += "<p class=\"caption\">" + EscapeHtml(figure->caption) + "</p>\n";
        }
        out += "</div>\n";
      } else if (const auto* pre = std::get_if<Section::Pre>(&block)) {
        out += "<pre>" + EscapeHtml(pre->text) + "</pre>\n";
      }
    }
    out += "</div>\n";
  }
  out += "</body>\n</html>\n";
  return out;
}

}  // namespace bumpless::report
