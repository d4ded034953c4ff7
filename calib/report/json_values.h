// SPDX-License-Identifier: Apache-2.0
#pragma once
// Typed reads of result.json's free-form blocks for the report's sections:
// a key that is missing or of another type reads as NaN or "", so a block
// written by another tool, or cut short, leaves out what it lacks.

#include <limits>
#include <nlohmann/json.hpp>
#include <string>

namespace rigcal::report_html {

inline double Number(const nlohmann::json& j, const char* key) {
  if (!j.is_object()) return std::numeric_limits<double>::quiet_NaN();
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>()
                                          : std::numeric_limits<double>::quiet_NaN();
}

inline std::string Text(const nlohmann::json& j, const char* key) {
  if (!j.is_object()) return {};
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

// The array at `key`, or an empty one.
inline const nlohmann::json& Array(const nlohmann::json& j, const char* key) {
  static const nlohmann::json empty = nlohmann::json::array();
  if (!j.is_object()) return empty;
  const auto it = j.find(key);
  return it != j.end() && it->is_array() ? *it : empty;
}

}  // namespace rigcal::report_html
