// SPDX-License-Identifier: Apache-2.0
#pragma once
// Runs `rigcal ARGS...` in-process for the command tests and keeps what it
// printed.

#include <sstream>
#include <string>
#include <vector>

#include "tools/rigcal/command.h"

namespace rigcal::cli {

struct CliRun {
  int status;
  std::string out;
  std::string err;
};

inline CliRun Rigcal(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const int status = RunRigcal(args, {out, err});
  return {status, out.str(), err.str()};
}

}  // namespace rigcal::cli
