// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one help layout of rigcal's commands and of rigcald, for an 80-100
// column terminal: the description wrapped at 96 columns, "Usage: rigcal
// COMMAND [OPTIONS]" with the program's name, each option on a line of its
// own (name, type, =default, REQUIRED) and its description wrapped below
// it, indented.

#include <CLI/CLI.hpp>
#include <memory>
#include <string>

namespace rigcal {

// `program` prefixes the usage line's name unless the name starts with it:
// "rigcal" turns "Usage: calibrate" into "Usage: rigcal calibrate".
std::shared_ptr<CLI::Formatter> MakeHelpFormatter(std::string program);

}  // namespace rigcal
