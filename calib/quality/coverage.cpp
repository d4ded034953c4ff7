// SPDX-License-Identifier: Apache-2.0
#include "calib/quality/coverage.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace rigcal {

namespace {

constexpr const char* kNinths[9] = {"top left", "top",         "top right", "left",        "centre",
                                    "right",    "bottom left", "bottom",    "bottom right"};

// Which ninth (0..8, row-major) pixel (col, row) lies in; outside: the nearest.
int NinthOf(int width, int height, double col, double row) {
  const int c =
      std::clamp(static_cast<int>(std::floor(3.0 * (col + 0.5) / std::max(1, width))), 0, 2);
  const int r =
      std::clamp(static_cast<int>(std::floor(3.0 * (row + 0.5) / std::max(1, height))), 0, 2);
  return 3 * r + c;
}

}  // namespace

void CellCentre(int width, int height, int cols, int rows, int c, int r, double* col, double* row) {
  *col = (c + 0.5) * width / cols - 0.5;
  *row = (r + 0.5) * height / rows - 0.5;
}

std::string PartOfImage(int width, int height, double col, double row) {
  return kNinths[NinthOf(width, height, col, row)];
}

CoverageGrid::CoverageGrid(int width, int height, int cols, int rows)
    : width_(std::max(1, width)),
      height_(std::max(1, height)),
      cols_(std::max(1, cols)),
      rows_(std::max(1, rows)),
      counts_(static_cast<size_t>(cols_ * rows_), 0) {}

void CoverageGrid::Add(double col, double row) {
  const double c = std::floor((col + 0.5) * cols_ / width_);
  const double r = std::floor((row + 0.5) * rows_ / height_);
  // NaN fails both tests too.
  if (!(c >= 0 && c < cols_ && r >= 0 && r < rows_)) return;
  ++counts_[static_cast<size_t>(static_cast<int>(r) * cols_ + static_cast<int>(c))];
}

double CoverageGrid::Fraction() const {
  const auto covered = std::count_if(counts_.begin(), counts_.end(), [](int n) { return n > 0; });
  return static_cast<double>(covered) / static_cast<double>(counts_.size());
}

std::string CoverageGrid::EmptiestParts() const {
  // Each empty cell counts for the ninth of the image its centre lies in.
  std::array<int, 9> empty{};
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      if (at(c, r) > 0) continue;
      double col = 0, row = 0;
      CellCentre(width_, height_, cols_, rows_, c, r, &col, &row);
      ++empty[static_cast<size_t>(NinthOf(width_, height_, col, row))];
    }
  }
  std::array<size_t, 9> order{};
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return empty[a] > empty[b]; });
  const int most = empty[order[0]];
  if (most == 0) return "";
  std::string parts;
  for (size_t k = 0; k < 3 && 2 * empty[order[k]] >= most; ++k) {
    const bool last = k == 2 || 2 * empty[order[k + 1]] < most;
    parts += (parts.empty() ? "" : last ? " and " : ", ") + std::string(kNinths[order[k]]);
  }
  return parts;
}

}  // namespace rigcal
