// SPDX-License-Identifier: Apache-2.0
#include "calib/export/export.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <utility>

// The export formats' names (export.h), apart from the exports themselves:
// what only parses a format list (rigcald's config, and its fuzz target) need
// not carry the fitting code.

namespace rigcal {
namespace {

constexpr std::array kFormats = {
    std::pair{ExportFormat::kOpenCv, std::string_view("opencv")},
    std::pair{ExportFormat::kRos, std::string_view("ros")},
    std::pair{ExportFormat::kKalibr, std::string_view("kalibr")},
    std::pair{ExportFormat::kColmap, std::string_view("colmap")},
    std::pair{ExportFormat::kMrcal, std::string_view("mrcal")},
};

}  // namespace

Expected<ExportFormat> ParseExportFormat(std::string_view name) {
  for (const auto& [format, text] : kFormats) {
    if (text == name) return format;
  }
  return MakeError(fmt::format("'{}' is not an export format ({})", name, kExportFormatNames));
}

std::string_view ExportFormatName(ExportFormat format) {
  for (const auto& [f, text] : kFormats) {
    if (f == format) return text;
  }
  return "";
}

bool IsDirectoryExport(ExportFormat format) {
  return format == ExportFormat::kRos || format == ExportFormat::kMrcal;
}

std::string_view DefaultExportName(ExportFormat format) {
  switch (format) {
    case ExportFormat::kOpenCv:
      return "opencv.yaml";
    case ExportFormat::kRos:
      return "ros";
    case ExportFormat::kKalibr:
      return "camchain.yaml";
    case ExportFormat::kColmap:
      return "rig_config.json";
    case ExportFormat::kMrcal:
      return "mrcal";
  }
  return "";
}

Expected<std::vector<ExportFormat>> ParseExportFormatList(std::string_view list) {
  std::vector<ExportFormat> formats;
  size_t start = 0;
  while (start <= list.size()) {
    size_t end = list.find(',', start);
    if (end == std::string_view::npos) end = list.size();
    std::string_view item = list.substr(start, end - start);
    while (!item.empty() && std::isspace(static_cast<unsigned char>(item.front()))) {
      item.remove_prefix(1);
    }
    while (!item.empty() && std::isspace(static_cast<unsigned char>(item.back()))) {
      item.remove_suffix(1);
    }
    if (!item.empty() || end < list.size()) {
      auto format = ParseExportFormat(item);
      if (!format.ok()) return format.failure();
      if (std::find(formats.begin(), formats.end(), *format) == formats.end()) {
        formats.push_back(*format);
      }
    }
    start = end + 1;
  }
  return formats;
}

}  // namespace rigcal
