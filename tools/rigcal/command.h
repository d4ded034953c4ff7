// SPDX-License-Identifier: Apache-2.0
#pragma once
// The rigcal command line: every subcommand is a plain function registered in
// one table (command.cpp, Commands()), so tests call them directly with an
// argument list and capture what they print. A command may have variants
// selected by a flag (`rigcal calibrate --daemon`): each is a table entry of
// its own.
//
// Exit status: 0 success, 1 failed (bad input, a device or solver error: one
// line on `err` says what and where), 2 usage error.

#include <filesystem>
#include <iosfwd>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "util/expected.h"

namespace CLI {
class App;
}

namespace rigcal::cli {

struct Io {
  std::ostream& out;
  std::ostream& err;
};

using CommandFn = int (*)(const std::vector<std::string>& args, Io io);

// Whether `out` is the process's stdout and that is a terminal (progress
// and live lines are redrawn in place there).
bool IsTerminal(const std::ostream& out);

struct Command {
  std::string_view name;
  std::string_view summary;
  CommandFn run;
  // A variant: runs instead of the plain command when this flag is among
  // the arguments. Empty for the plain command.
  std::string_view flag = {};
};

std::span<const Command> Commands();

// Runs `rigcal ARGS...` (ARGS without the program name).
int RunRigcal(const std::vector<std::string>& args, Io io);

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitUsage = 2;

// Parses `args` into `app`. Returns true when the command should run; false
// when it is done, with *exit_code set: 0 after --help, 2 after a usage error
// (one line on io.err).
bool ParseCommandLine(CLI::App& app, const std::vector<std::string>& args, Io io, int* exit_code);

// The subcommands (one file each).
int RunFieldCommand(const std::vector<std::string>& args, Io io);
int RunFieldLayoutCommand(const std::vector<std::string>& args, Io io);
int RunCamerasCommand(const std::vector<std::string>& args, Io io);
int RunGrabCommand(const std::vector<std::string>& args, Io io);
int RunCalibrateCommand(const std::vector<std::string>& args, Io io);
int RunFieldCaptureCommand(const std::vector<std::string>& args, Io io);
int RunStatusCommand(const std::vector<std::string>& args, Io io);
int RunTriggerCommand(const std::vector<std::string>& args, Io io);
int RunWebCommand(const std::vector<std::string>& args, Io io);
int RunDaemonCalibrateCommand(const std::vector<std::string>& args, Io io);
int RunSimulateCommand(const std::vector<std::string>& args, Io io);
int RunDemoCommand(const std::vector<std::string>& args, Io io);
int RunTargetCommand(const std::vector<std::string>& args, Io io);
int RunDecodeCommand(const std::vector<std::string>& args, Io io);
int RunExportCommand(const std::vector<std::string>& args, Io io);
int RunReportCommand(const std::vector<std::string>& args, Io io);
int RunCompareCommand(const std::vector<std::string>& args, Io io);
int RunProjectCommand(const std::vector<std::string>& args, Io io);
int RunUnprojectCommand(const std::vector<std::string>& args, Io io);
int RunUndistortCommand(const std::vector<std::string>& args, Io io);

// The table of `rigcal compare RESULT TRUTH` (also printed by `rigcal demo`);
// *beyond is set when max_z > 0 and an error exceeds max_z sigma.
Expected<std::string> CompareResultWithTruthFile(const std::filesystem::path& result,
                                                 const std::filesystem::path& truth, double max_z,
                                                 bool* beyond);

}  // namespace rigcal::cli
