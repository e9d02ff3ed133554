// libFuzzer target: the text log reader (CSV / delimited / DAQ text) with ValidateLog.
//
// The first byte picks the options (delimiter, a column mapping without a header row, a
// uniform grid), the rest is the file. Expected outcome of a bad input: LogError.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "bumpless/identification/log.h"
#include "bumpless/io/log_reader.h"

namespace id = bumpless::identification;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const unsigned choice = data[0];
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  bumpless::io::LogReadOptions options;
  constexpr bumpless::io::Delimiter kDelimiters[] = {
      bumpless::io::Delimiter::kAuto, bumpless::io::Delimiter::kComma,
      bumpless::io::Delimiter::kSemicolon, bumpless::io::Delimiter::kTab,
      bumpless::io::Delimiter::kWhitespace};
  options.delimiter = kDelimiters[choice % 5];
  if (choice & 0x08) {  // a raw DAQ export: no header row, columns by number, scaled
    options.header_row = false;
    options.skip_lines = (choice >> 6) & 0x3;
    options.columns = {{"t", "", 1, 1e-3, 0.0, "s"},
                       {"y", "", 3, 10.0, 0.0, "mm"},
                       {"F", "", 2, 9806.65, 1.0, "N"}};
  } else if (choice & 0x10) {  // mapping by header name
    options.columns = {{"y", "pos", 0, 1.0, 0.0, "um"}, {"F", "force", 0, 1.0, 0.0, "daN"}};
    options.dt = 1e-3;
  }
  if (choice & 0x20) options.dt = 1e-3;
  options.min_samples = 2;
  try {
    const id::Log log = bumpless::io::ParseTextLog(text, "fuzz.csv", options);
    // What the readers promise: finite values, no repeated time (a step back is a joint,
    // log.h; c78b4e7), equal lengths.
    for (std::size_t i = 0; i < log.size(); ++i) {
      if (!std::isfinite(log.t[i]) || !std::isfinite(log.y[i])) std::abort();
      if (i > 0 && !(log.t[i] != log.t[i - 1])) std::abort();
    }
    if (log.y.size() != log.size() || log.line.size() != log.size()) std::abort();
  } catch (const id::LogError&) {
  }
  return 0;
}
