// SPDX-License-Identifier: Apache-2.0
#pragma once
// Logging through spdlog. Subsystems and devices get their own named logger
// so every line says where it came from ("[cam3] DQBUF failed: ...").

#include <spdlog/spdlog.h>

#include <memory>
#include <string>

namespace rigcal {

// The process-wide logger (stderr), created on first use.
std::shared_ptr<spdlog::logger> Log();

// A logger whose lines carry `prefix` (e.g. a camera id), sharing the
// process-wide sinks and level.
std::shared_ptr<spdlog::logger> PrefixedLog(const std::string& prefix);

// "trace", "debug", "info", "warn", "error", "off"; false when unknown.
bool SetLogLevel(const std::string& level);

}  // namespace rigcal
