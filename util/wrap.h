// SPDX-License-Identifier: Apache-2.0
#pragma once
// Text for a terminal: one long line broken at spaces into lines of at most
// `width` bytes (a word longer than that stands alone), every line after the
// first indented by `indent` spaces; each line ends in '\n'.

#include <string>
#include <string_view>

namespace rigcal {

inline std::string WrapText(std::string_view text, size_t indent, size_t width = 100) {
  std::string out, line;
  const std::string pad(indent, ' ');
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find(' ', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view word = text.substr(start, end - start);
    start = end + 1;
    if (word.empty()) continue;
    if (!line.empty() && line.size() + 1 + word.size() > width) {
      out += line + '\n';
      line = pad;
    } else if (!line.empty() && line != pad) {
      line += ' ';
    }
    line += word;
  }
  if (!line.empty() && line != pad) out += line + '\n';
  return out;
}

}  // namespace rigcal
