// SPDX-License-Identifier: Apache-2.0
#include "tools/rigcal/command.h"

#include <unistd.h>
#include <CLI/CLI.hpp>

#include <iostream>

#include <algorithm>
#include <array>
#include <memory>
#include <ostream>

#include "tools/help/help_formatter.h"

namespace rigcal::cli {
namespace {

constexpr std::array kCommands = {
    Command{"field", "check a field file and summarise it", &RunFieldCommand},
    Command{"field", "write an unsurveyed field file from a description of its planes",
            &RunFieldLayoutCommand, "layout"},
    Command{"cameras", "list cameras, their formats and controls; set controls",
            &RunCamerasCommand},
    Command{"grab", "stream epochs from all cameras; report rates, drops, faults", &RunGrabCommand},
    Command{"calibrate", "calibrate a rig from epoch sessions (result.json)", &RunCalibrateCommand},
    Command{"calibrate", "ask a running rigcald to calibrate its stored epochs",
            &RunDaemonCalibrateCommand, "--daemon"},
    Command{"capture", "capture epochs in the field: live per-camera lines, decoding, storage",
            &RunFieldCaptureCommand},
    Command{"status", "show the state of a running rigcald", &RunStatusCommand},
    Command{"trigger", "ask a running rigcald to capture an epoch now", &RunTriggerCommand},
    Command{"web", "serve the field page for a running rigcald", &RunWebCommand},
    Command{"simulate", "simulate a field, a rig and rendered epochs with their truth",
            &RunSimulateCommand},
    Command{"target", "printable SVG/PDF sheets of markers and field planes", &RunTargetCommand},
    Command{"demo", "rigcald end to end on a virtual 8-camera rig (the embedded default)",
            &RunDemoCommand},
    Command{"decode", "find, measure and label markers in images (JSON)", &RunDecodeCommand},
    Command{"export", "write a calibration for OpenCV, ROS, Kalibr, COLMAP or mrcal",
            &RunExportCommand},
    Command{"report", "one self-contained HTML page of a calibration, with plots",
            &RunReportCommand},
    Command{"compare", "compare a result with a simulation's truth, parameter by parameter",
            &RunCompareCommand},
    Command{"project", "project points into a calibrated camera, with its own lens model",
            &RunProjectCommand},
    Command{"unproject", "unproject pixels of a calibrated camera to rays", &RunUnprojectCommand},
    Command{"undistort", "resample a calibrated camera's images to a pinhole",
            &RunUndistortCommand},
};

void PrintUsage(std::ostream& out) {
  out << "rigcal " << RIGCAL_VERSION
      << " - calibration of multi-camera rigs\n\n"
         "usage: rigcal [--version] [--help] COMMAND [ARGS...]\n\ncommands:\n";
  auto name_of = [](const Command& c) {
    return std::string(c.name) + (c.flag.empty() ? "" : " " + std::string(c.flag));
  };
  size_t width = 0;
  for (const Command& c : kCommands) width = std::max(width, name_of(c).size());
  for (const Command& c : kCommands) {
    const std::string name = name_of(c);
    out << "  " << name << std::string(width + 2 - name.size(), ' ') << c.summary << '\n';
  }
  out << "\n'rigcal COMMAND --help' describes a command.\n";
}

// Greedy word wrap at `width` columns.
}  // namespace

std::span<const Command> Commands() { return kCommands; }

bool IsTerminal(const std::ostream& out) { return &out == &std::cout && ::isatty(STDOUT_FILENO); }

bool ParseCommandLine(CLI::App& app, const std::vector<std::string>& args, Io io, int* exit_code) {
  app.formatter(MakeHelpFormatter("rigcal"));
  // CLI11 consumes a vector from its back.
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  try {
    app.parse(reversed);
  } catch (const CLI::CallForHelp&) {
    io.out << app.help();
    *exit_code = kExitOk;
    return false;
  } catch (const CLI::CallForAllHelp&) {
    io.out << app.help("", CLI::AppFormatMode::All);
    *exit_code = kExitOk;
    return false;
  } catch (const CLI::ParseError& e) {
    io.err << "rigcal " << app.get_name() << ": " << e.what() << '\n';
    *exit_code = kExitUsage;
    return false;
  }
  return true;
}

int RunRigcal(const std::vector<std::string>& args, Io io) {
  if (args.size() >= 2 && args[0] == "help") {
    // "rigcal help calibrate" is "rigcal calibrate --help".
    std::vector<std::string> asked(args.begin() + 1, args.end());
    asked.push_back("--help");
    return RunRigcal(asked, io);
  }
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    PrintUsage(io.out);
    return args.empty() ? kExitUsage : kExitOk;
  }
  if (args[0] == "--version") {
    io.out << "rigcal " << RIGCAL_VERSION << '\n';
    return kExitOk;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  const Command* chosen = nullptr;
  for (const Command& c : kCommands) {
    if (args[0] != c.name) continue;
    if (c.flag.empty()) {
      if (chosen == nullptr) chosen = &c;
    } else if (std::find(rest.begin(), rest.end(), c.flag) != rest.end()) {
      chosen = &c;
      break;
    }
  }
  if (chosen != nullptr) return chosen->run(rest, io);
  io.err << "rigcal: unknown command '" << args[0] << "' (see 'rigcal --help')\n";
  return kExitUsage;
}

}  // namespace rigcal::cli
