#include <CLI/CLI.hpp>

#include <ostream>

#include "calib/field/field.h"
#include "tools/rigcal/command.h"

namespace rigcal::cli {

int RunFieldCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app("Checks a field file against the rules of formats.md and summarises it.", "field");
  std::string path;
  app.add_option("FIELD", path, "field.csv to check")->required();
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;

  const auto field = ReadFieldFile(path);
  if (!field.ok()) {
    io.err << field.error() << '\n';
    return kExitFailed;
  }
  size_t coded = 0;
  for (const FieldMarker& m : field->markers) coded += m.kind == MarkerKind::kCoded;
  io.out << path << ": " << field->markers.size() << " markers, " << coded << " coded, "
         << field->markers.size() - coded << " common\n";
  return kExitOk;
}

}  // namespace rigcal::cli
