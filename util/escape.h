// SPDX-License-Identifier: Apache-2.0
#pragma once
// Text quoted from a bad input (a field value, a file name from JSON) may
// hold control bytes: a newline, an escape sequence. In a message they become
// visible escapes, "\n", "\t", "\x1b", so the message stays one line and
// never drives the terminal.

#include <string>

namespace rigcal {

inline std::string EscapeControlBytes(std::string text) {
  static constexpr char kHex[] = "0123456789abcdef";
  size_t bad = 0;
  for (const char c : text) bad += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f);
  if (bad == 0) return text;
  std::string out;
  out.reserve(text.size() + 3 * bad);
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u != 0x7f) {
      out.push_back(c);
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\r') {
      out += "\\r";
    } else {
      out += {'\\', 'x', kHex[u >> 4], kHex[u & 15]};
    }
  }
  return out;
}

}  // namespace rigcal
