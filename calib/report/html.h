// SPDX-License-Identifier: Apache-2.0
#pragma once
// Pieces of the report's HTML shared by its sections (report.cpp,
// field_section.cpp): numbers as text, figures and notes. Every text that
// reaches the page is escaped.

#include <cmath>
#include <cstdio>
#include <string>

#include "calib/report/svg.h"

namespace rigcal::report_html {

// `v` with `decimals` decimals; "-" when not finite.
inline std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// A figure: inline SVG and its caption (`caption` is HTML, escaped by the
// caller).
inline std::string Figure(const std::string& id, const std::string& caption,
                          const std::string& svg) {
  return "<figure id=\"" + XmlEscape(id) + "\">" + svg + "<figcaption>" + caption +
         "</figcaption></figure>\n";
}

inline std::string Note(const std::string& text) {
  return "<p class=\"note\">" + XmlEscape(text) + "</p>\n";
}

}  // namespace rigcal::report_html
