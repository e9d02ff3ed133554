// A self-contained HTML report: document model + renderer with one embedded stylesheet.
//
// Structure of the output (one file, UTF-8, no scripts, no external fonts or resources; a
// Content-Security-Policy meta tag forbids everything but the inline stylesheet and data: images,
// so a browser refuses, and logs, anything that slips in):
//
//   <!DOCTYPE html> <html lang="en"> <head> meta charset, CSP, title, <style> </head>
//   <body> <h1>title</h1> provenance table (AddMeta) , table of contents (>= 2 sections)
//     <div class="section" id=...><h2>heading</h2> blocks... </div> ...
//
// Blocks: h3 sub-headings with ids, paragraphs, tables (header row, cells with an optional
// CellClass: pass / fail / warn / num), summary boxes (title, status, key-value items), figures
// (inline SVG from RenderSvg, with a caption) and <pre> blocks. All text is escaped (EscapeHtml);
// only figure SVG markup is embedded verbatim.
//
// The markup is polyglot: well-formed XML as well as HTML5 (void elements self-closed, every
// element closed, attributes quoted), so `xmllint --noout` can check the whole page including
// the SVGs. It uses only HTML4 element names (div, not section) so that `xmllint --html`, whose
// libxml2 2.9 parser knows HTML4 only, objects to nothing but the inline SVG element names.
//
// Stylesheet: readable on screen (max width 1100 px, sans-serif, zebra data tables) and
// printable (@media print: A4 margins, every section starts on a new page, figures, tables and
// summary boxes are not split, SVGs at most 100 % wide).
//
// Rendering is deterministic: the same document gives the same bytes.
#pragma once

#include <deque>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "bumpless/report/svg_plot.h"

namespace bumpless::report {

/// HTML-escaped text: the same mapping as EscapeXml (escape.h), safe in text and attributes.
std::string EscapeHtml(std::string_view text);

/// Visual class of a table cell or summary box (CSS classes "pass", "fail", "warn", "num").
enum class CellClass { kNone, kPass, kFail, kWarn, kNumber };

/// One table cell: text (escaped on output) and an optional class.
struct Cell {
  Cell() = default;
  Cell(std::string cell_text, CellClass cell_class = CellClass::kNone)  // NOLINT: implicit
      : text(std::move(cell_text)), cls(cell_class) {}
  Cell(const char* cell_text, CellClass cell_class = CellClass::kNone)  // NOLINT: implicit
      : text(cell_text), cls(cell_class) {}
  std::string text;
  CellClass cls = CellClass::kNone;
};

/// A table: optional caption, one header row, rows of exactly header.size() cells.
struct Table {
  std::string caption;
  std::vector<std::string> header;
  std::vector<std::vector<Cell>> rows;
};

/// A framed box of key facts, coloured by status (kPass green, kFail red, kWarn amber).
struct SummaryBox {
  std::string title;
  CellClass status = CellClass::kNone;
  std::vector<std::pair<std::string, std::string>> items;  // (key, value)
};

/// One section: an h2 heading with an id and a sequence of blocks. Obtained from
/// HtmlDocument::AddSection; the reference stays valid as long as the document lives.
class Section {
 public:
  Section(std::string id, std::string heading);

  /// h3 sub-heading with an id (see HtmlDocument::AddSection for the id rule).
  /// @throws std::invalid_argument naming the id if it is not a valid id.
  Section& AddHeading(std::string id, std::string text);
  Section& AddParagraph(std::string text);
  /// @throws std::invalid_argument naming the table (caption) and the row whose cell count
  ///         differs from the header's, or if the header is empty.
  Section& AddTable(Table table);
  Section& AddSummary(SummaryBox box);
  /// Renders `chart` with RenderSvg now (the chart's data may be released afterwards).
  /// @throws what RenderSvg throws.
  Section& AddChart(const ChartSpec& chart, std::string caption = {});
  /// Embeds trusted SVG markup verbatim (e.g. from RenderSvg).
  /// @throws std::invalid_argument if `svg` does not start with "<svg" and end with "</svg>".
  Section& AddSvg(std::string svg, std::string caption = {});
  /// Preformatted text (logs, configuration), escaped.
  Section& AddPre(std::string text);

  const std::string& id() const { return id_; }
  const std::string& heading() const { return heading_; }

 private:
  friend class HtmlDocument;
  struct Heading {
    std::string id;
    std::string text;
  };
  struct Paragraph {
    std::string text;
  };
  struct Figure {
    std::string svg;
    std::string caption;
  };
  struct Pre {
    std::string text;
  };
  using Block = std::variant<Heading, Paragraph, Table, SummaryBox, Figure, Pre>;

  std::string id_;
  std::string heading_;
  std::vector<Block> blocks_;
};

/// The whole report.
class HtmlDocument {
 public:
  explicit HtmlDocument(std::string title);

  /// One provenance line under the title (e.g. "bumpless version", "config SHA-256").
  void AddMeta(std::string key, std::string value);

  /// Appends a section. Ids: an ASCII letter followed by letters, digits, '-' or '_'; unique
  /// in the document (checked by Render, sections and sub-headings together).
  /// @throws std::invalid_argument naming the id if it is not a valid id.
  Section& AddSection(std::string id, std::string heading);

  /// The complete HTML file.
  /// @throws std::invalid_argument naming a duplicated id and the section where it recurs.
  std::string Render() const;

 private:
  std::string title_;
  std::vector<std::pair<std::string, std::string>> meta_;
  std::deque<Section> sections_;  // deque: references returned by AddSection stay valid
};

}  // namespace bumpless::report
