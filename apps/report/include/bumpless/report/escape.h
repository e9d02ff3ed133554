// Text escaping shared by the SVG and HTML writers.
//
// EscapeXml maps  &  <  >  "  '  to  &amp;  &lt;  &gt;  &quot;  &#39;  so the result is safe
// both as element text and inside a double- or single-quoted attribute, in XML and in HTML.
// It also makes any input well-formed for an XML 1.0 parser:
//   - bytes that are not valid UTF-8 (stray continuation bytes, overlong forms, surrogates,
//     code points > U+10FFFF, truncated sequences) become U+FFFD, one per rejected byte;
//   - C0 control characters other than TAB, LF and CR (not allowed in XML 1.0) become U+FFFD.
// Valid UTF-8 text passes through unchanged apart from the five characters above.
#pragma once

#include <string>
#include <string_view>

namespace bumpless::report {

/// Escaped, well-formed UTF-8 copy of `text` for XML/HTML text and attribute values.
std::string EscapeXml(std::string_view text);

}  // namespace bumpless::report
