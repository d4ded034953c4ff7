// SPDX-License-Identifier: Apache-2.0
#pragma once
// Range checks of command-line values with short messages ("--threads: 0 is
// not 1 to 256"). CLI11's PositiveNumber and NonNegativeNumber print their
// range up to DBL_MAX in full, 309 digits.

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace rigcal::cli {

namespace option_checks_internal {

inline std::string Shown(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// Empty when `text` is a finite number in [low, high] (low excluded when
// `open_low`), else the message.
inline std::string Check(const std::string& text, double low, bool open_low, double high) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  std::string shown = text.substr(0, 40);
  if (text.size() > 40) shown += "...";
  if (end == text.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    return shown + " is not a number";
  const bool ok = (open_low ? v > low : v >= low) && v <= high;
  if (ok) return {};
  if (std::isinf(high))
    return shown + " is not " + (open_low ? "above " : "at least ") + Shown(low);
  return shown + " is not " +
         (open_low ? "above " + Shown(low) + " and up to " : Shown(low) + " to ") + Shown(high);
}

}  // namespace option_checks_internal

// low <= value <= high.
inline CLI::Validator Within(double low, double high) {
  return CLI::Validator(
      [=](std::string& in) { return option_checks_internal::Check(in, low, false, high); },
      option_checks_internal::Shown(low) + " to " + option_checks_internal::Shown(high));
}

// value > low (and <= high).
inline CLI::Validator Above(double low, double high = INFINITY) {
  return CLI::Validator(
      [=](std::string& in) { return option_checks_internal::Check(in, low, true, high); },
      "above " + option_checks_internal::Shown(low));
}

// value >= low.
inline CLI::Validator AtLeast(double low) { return Within(low, INFINITY); }

}  // namespace rigcal::cli
