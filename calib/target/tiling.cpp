// SPDX-License-Identifier: Apache-2.0
#include "calib/target/tiling.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace rigcal {
namespace {

constexpr double kLineMm = 0.25;  // width of the marks' lines
constexpr double kTextMm = 2.5;   // the tiles' captions
constexpr double kIndexMargin = 15.0;

PrintedShape Box(const Eigen::Vector2d& min, const Eigen::Vector2d& max, bool black = true) {
  PrintedShape s;
  s.type = PrintedShape::Type::kRect;
  s.centre = 0.5 * (min + max);
  s.half_size = 0.5 * (max - min);
  s.black = black;
  return s;
}

PrintedShape Disk(const Eigen::Vector2d& centre, double radius, bool black) {
  PrintedShape s;
  s.type = PrintedShape::Type::kDisk;
  s.centre = centre;
  s.radius = radius;
  s.black = black;
  return s;
}

// A line from a to b, horizontal or vertical.
PrintedShape Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d h = Eigen::Vector2d::Constant(0.5 * kLineMm);
  return Box(a.cwiseMin(b) - h, a.cwiseMax(b) + h);
}

void Outline(const Eigen::Vector2d& min, const Eigen::Vector2d& max,
             std::vector<PrintedShape>* out) {
  out->push_back(Line(min, {max.x(), min.y()}));
  out->push_back(Line({min.x(), max.y()}, max));
  out->push_back(Line(min, {min.x(), max.y()}));
  out->push_back(Line({max.x(), min.y()}, max));
}

// A ring with a cross through it, centred on `at`.
void RegistrationMark(const Eigen::Vector2d& at, double size, std::vector<PrintedShape>* out) {
  out->push_back(Disk(at, 0.35 * size, true));
  out->push_back(Disk(at, 0.35 * size - kLineMm, false));
  out->push_back(
      Line(at - Eigen::Vector2d(0.5 * size, 0.0), at + Eigen::Vector2d(0.5 * size, 0.0)));
  out->push_back(
      Line(at - Eigen::Vector2d(0.0, 0.5 * size), at + Eigen::Vector2d(0.0, 0.5 * size)));
}

Eigen::Vector2d ShapeHalfExtent(const PrintedShape& s) {
  return s.type == PrintedShape::Type::kDisk ? Eigen::Vector2d::Constant(s.radius) : s.half_size;
}

std::string RowName(int row) {
  std::string name;
  for (int r = row + 1; r > 0; r = (r - 1) / 26)
    name.insert(name.begin(), static_cast<char>('A' + (r - 1) % 26));
  return name;
}

int TilesAlong(double length, double content, double overlap) {
  if (length <= content + 1e-9) return 1;
  return static_cast<int>(std::ceil((length - overlap) / (content - overlap) - 1e-9));
}

}  // namespace

Status TileOptions::Validate() const {
  if (!(paper_width_mm > 0.0) || !(paper_height_mm >= 0.0)) {
    return MakeError("tiling: the paper size must be > 0");
  }
  if (!(overlap_mm >= 0.0) || !(margin_mm >= 0.0)) {
    return MakeError("tiling: overlap and margin must be >= 0");
  }
  const double smallest =
      paper_height_mm > 0.0 ? std::min(paper_width_mm, paper_height_mm) : paper_width_mm;
  if (smallest - 2.0 * margin_mm <= overlap_mm + 10.0) {
    return MakeError(fmt::format(
        "tiling: {:.0f} mm paper less two {:.0f} mm margins leaves too little beyond the {:.0f} mm "
        "overlap",
        smallest, margin_mm, overlap_mm));
  }
  return OkStatus();
}

std::string TileGrid::Name(int column, int row) const {
  if (roll) return std::to_string(column + row + 1);
  return RowName(row) + std::to_string(column + 1);
}

Expected<TileGrid> PlanTiles(const Eigen::Vector2d& size, const TileOptions& o) {
  if (const Status s = o.Validate(); !s.ok()) return s.failure();
  if (!(size.x() > 0.0) || !(size.y() > 0.0)) return MakeError("tiling: the sheet is empty");
  const double m = o.margin_mm;
  std::vector<TileGrid> choices;
  if (o.paper_height_mm > 0.0) {
    const double a = std::min(o.paper_width_mm, o.paper_height_mm);
    const double b = std::max(o.paper_width_mm, o.paper_height_mm);
    for (const Eigen::Vector2d& paper : {Eigen::Vector2d(a, b), Eigen::Vector2d(b, a)}) {
      TileGrid g;
      g.paper = paper;
      g.content = paper - Eigen::Vector2d::Constant(2.0 * m);
      g.columns = TilesAlong(size.x(), g.content.x(), o.overlap_mm);
      g.rows = TilesAlong(size.y(), g.content.y(), o.overlap_mm);
      choices.push_back(g);
    }
  } else {
    // Strips across the roll, each as long as the sheet: side by side
    // (columns) or one under the other (rows).
    const double across = o.paper_width_mm - 2.0 * m;
    TileGrid columns;
    columns.roll = true;
    columns.paper = {o.paper_width_mm, size.y() + 2.0 * m};
    columns.content = {across, size.y()};
    columns.columns = TilesAlong(size.x(), across, o.overlap_mm);
    columns.rows = 1;
    TileGrid rows = columns;
    rows.paper = {size.x() + 2.0 * m, o.paper_width_mm};
    rows.content = {size.x(), across};
    rows.columns = 1;
    rows.rows = TilesAlong(size.y(), across, o.overlap_mm);
    choices = {columns, rows};
  }
  TileGrid best = choices[0];
  if (choices[1].count() < best.count()) best = choices[1];
  best.step = best.content - Eigen::Vector2d::Constant(o.overlap_mm);
  return best;
}

Expected<Sheet> TileSheet(const Sheet& sheet, const TileOptions& o, TileGrid* grid_out) {
  if (sheet.pages.size() != 1) return MakeError("tiling: the sheet must have one page");
  const SheetPage& source = sheet.pages[0];
  if (source.clipped) return MakeError("tiling: the sheet is a tile already");
  const Eigen::Vector2d size(source.width_mm, source.height_mm);
  auto planned = PlanTiles(size, o);
  if (!planned.ok()) return planned.failure();
  const TileGrid g = *planned;
  if (grid_out) *grid_out = g;
  const double m = o.margin_mm;
  const std::string title = o.title.empty() ? std::string("sheet") : o.title;
  const std::string paper_name =
      g.roll ? fmt::format("a {:.0f} mm roll", o.paper_width_mm)
             : fmt::format("{:.0f} x {:.0f} mm paper", g.paper.x(), g.paper.y());
  const int pages = g.count() + 1;

  Sheet out;
  // The index page.
  {
    SheetPage index;
    if (g.roll) {
      index.width_mm = size.x() >= size.y() ? 297.0 : 210.0;
      index.height_mm = size.x() >= size.y() ? 210.0 : 297.0;
    } else {
      index.width_mm = g.paper.x();
      index.height_mm = g.paper.y();
    }
    const std::vector<std::string> lines = {
        fmt::format("{}: {:.0f} x {:.0f} mm at true size on {} tile(s), {} column(s) x {} row(s), "
                    "of {}",
                    title, size.x(), size.y(), g.count(), g.columns, g.rows, paper_name),
        fmt::format("content {:.0f} x {:.0f} mm per tile, {:.0f} mm margins, {:.0f} mm overlap; "
                    "pages 2-{}: tiles {} to {}, row by row",
                    g.content.x(), g.content.y(), m, o.overlap_mm, pages, g.Name(0, 0),
                    g.Name(g.columns - 1, g.rows - 1)),
        "print at 100 % (no 'fit to page') and check the 50 mm bar on every tile;",
        "trim each tile's left and top margins at its crop marks and lay it on its neighbours'",
        "registration marks (ring and cross: where the next tile's content begins)."};
    double y = kIndexMargin;
    for (const std::string& line : lines) {
      index.texts.push_back({{kIndexMargin, y}, 3.0, line});
      y += 5.0;
    }
    const Eigen::Vector2d map_min(kIndexMargin, y + 3.0);
    const Eigen::Vector2d map_size = Eigen::Vector2d(index.width_mm, index.height_mm) - map_min -
                                     Eigen::Vector2d::Constant(kIndexMargin);
    const double k = std::min(map_size.x() / size.x(), map_size.y() / size.y());
    if (k > 0.0) {
      index.clipped = ScaledShapes(source, map_min, k);
      Outline(map_min, map_min + k * size, &index.shapes);
      for (int r = 0; r < g.rows; ++r) {
        for (int c = 0; c < g.columns; ++c) {
          const Eigen::Vector2d from(c * g.step.x(), r * g.step.y());
          const Eigen::Vector2d to = (from + g.content).cwiseMin(size);
          Outline(map_min + k * from, map_min + k * to, &index.shapes);
          const double text = std::clamp(0.3 * k * (to - from).minCoeff(), 1.5, 6.0);
          index.texts.push_back(
              {map_min + k * (0.5 * (from + to)) - Eigen::Vector2d(0.6 * text, -0.35 * text), text,
               g.Name(c, r)});
        }
      }
    }
    out.pages.push_back(std::move(index));
  }

  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.columns; ++c) {
      const Eigen::Vector2d from(c * g.step.x(), r * g.step.y());
      const Eigen::Vector2d to = (from + g.content).cwiseMin(size);
      const Eigen::Vector2d shift = Eigen::Vector2d::Constant(m) - from;
      SheetPage tile;
      tile.width_mm = g.paper.x();
      tile.height_mm = g.paper.y();
      SheetClip clip;
      clip.min = from + shift;
      clip.max = to + shift;
      for (PrintedShape s : source.shapes) {
        const Eigen::Vector2d half = ShapeHalfExtent(s);
        if ((s.centre + half).x() < from.x() || (s.centre - half).x() > to.x() ||
            (s.centre + half).y() < from.y() || (s.centre - half).y() > to.y()) {
          continue;
        }
        s.centre += shift;
        clip.shapes.push_back(s);
      }
      for (SheetText t : source.texts) {
        // A caption runs right of and above its baseline start.
        if (t.position.x() > to.x() || t.position.y() - t.size_mm > to.y() ||
            t.position.y() < from.y() || t.position.x() + 200.0 * t.size_mm < from.x()) {
          continue;
        }
        t.position += shift;
        clip.texts.push_back(t);
      }
      const Eigen::Vector2d lo = clip.min, hi = clip.max;
      tile.clipped = std::move(clip);

      // Crop marks at the content area's corners, in the margin.
      const double gap = 1.0, mark = std::max(0.0, std::min(6.0, m - gap - 1.0));
      if (mark > 0.0) {
        for (const double x : {lo.x(), hi.x()}) {
          for (const double y : {lo.y(), hi.y()}) {
            const double sx = x == lo.x() ? -1.0 : 1.0, sy = y == lo.y() ? -1.0 : 1.0;
            tile.shapes.push_back(Line({x + sx * gap, y}, {x + sx * (gap + mark), y}));
            tile.shapes.push_back(Line({x, y + sy * gap}, {x, y + sy * (gap + mark)}));
          }
        }
      }
      // Where the next column's and the next row's content begin.
      const double ring = std::min(7.0, m - 2.0);
      std::string next;
      if (c + 1 < g.columns) {
        const double x = lo.x() + g.step.x();
        if (mark > 0.0) {
          tile.shapes.push_back(Line({x, lo.y() - gap}, {x, lo.y() - gap - mark}));
          tile.shapes.push_back(Line({x, hi.y() + gap}, {x, hi.y() + gap + mark}));
        }
        if (ring >= 3.0) RegistrationMark({x, hi.y() + 0.5 * m}, ring, &tile.shapes);
        next += fmt::format("; {} begins at the right marks", g.Name(c + 1, r));
      }
      if (r + 1 < g.rows) {
        const double y = lo.y() + g.step.y();
        if (mark > 0.0) {
          tile.shapes.push_back(Line({lo.x() - gap, y}, {lo.x() - gap - mark, y}));
          tile.shapes.push_back(Line({hi.x() + gap, y}, {hi.x() + gap + mark, y}));
        }
        if (ring >= 3.0) RegistrationMark({hi.x() + 0.5 * m, y}, ring, &tile.shapes);
        next += fmt::format("; {} begins at the lower marks", g.Name(c, r + 1));
      }
      const std::string place =
          g.roll ? fmt::format("strip {} of {}", c + r + 1, g.count())
                 : fmt::format("row {} of {}, column {} of {}", r + 1, g.rows, c + 1, g.columns);
      tile.texts.push_back(
          {{lo.x() + 2.0, std::max(kTextMm, lo.y() - 0.5 * m + 0.5 * kTextMm)},
           kTextMm,
           fmt::format("{} tile {} ({}), page {} of {}; sheet {:.0f}-{:.0f} x {:.0f}-{:.0f} mm{}",
                       title, g.Name(c, r), place, out.pages.size() + 1, pages, from.x(), to.x(),
                       from.y(), to.y(), next)});
      // A 50 mm scale bar in the bottom margin.
      const double bar_y = hi.y() + 0.5 * m;
      tile.shapes.push_back(Box({lo.x(), bar_y - 0.4}, {lo.x() + 50.0, bar_y + 0.4}));
      tile.texts.push_back({{lo.x() + 52.0, bar_y + 0.4 * kTextMm}, kTextMm, "50 mm"});
      out.pages.push_back(std::move(tile));
    }
  }
  return out;
}

bool ParsePaper(const std::string& text, double* width_mm, double* height_mm) {
  if (text == "a4") {
    *width_mm = 210.0;
    *height_mm = 297.0;
    return true;
  }
  if (text == "a3") {
    *width_mm = 297.0;
    *height_mm = 420.0;
    return true;
  }
  auto number = [](const std::string& s, double* v) {
    const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
    return !s.empty() && ec == std::errc() && p == s.data() + s.size() && *v > 0.0;
  };
  if (text.rfind("roll:", 0) == 0) {
    *height_mm = 0.0;
    return number(text.substr(5), width_mm);
  }
  const size_t x = text.find('x');
  return x != std::string::npos && number(text.substr(0, x), width_mm) &&
         number(text.substr(x + 1), height_mm);
}

}  // namespace rigcal
