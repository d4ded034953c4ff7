// SPDX-License-Identifier: Apache-2.0
#include "util/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

#include <mutex>

namespace rigcal {
namespace {

std::mutex g_mutex;

std::shared_ptr<spdlog::logger> MakeRoot() {
  auto logger = spdlog::stderr_color_mt("rigcal");
  logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ [%n] %v");
  logger->set_level(spdlog::level::info);
  return logger;
}

}  // namespace

std::shared_ptr<spdlog::logger> Log() {
  std::lock_guard lock(g_mutex);
  static std::shared_ptr<spdlog::logger> root = MakeRoot();
  return root;
}

std::shared_ptr<spdlog::logger> PrefixedLog(const std::string& prefix) {
  auto root = Log();
  std::lock_guard lock(g_mutex);
  if (auto existing = spdlog::get(prefix)) return existing;
  auto logger = root->clone(prefix);
  logger->set_level(root->level());
  spdlog::register_logger(logger);
  return logger;
}

bool SetLogLevel(const std::string& level) {
  const auto parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off") return false;
  Log()->set_level(parsed);
  spdlog::apply_all([parsed](const std::shared_ptr<spdlog::logger>& l) { l->set_level(parsed); });
  return true;
}

}  // namespace rigcal
