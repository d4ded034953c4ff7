// SPDX-License-Identifier: Apache-2.0
#pragma once
// The service manager's notification protocol (Type=notify): READY, STATUS
// lines, and WATCHDOG pings. Through libsystemd when it was found at build
// time; without it, or when not started by systemd, every call is a no-op.

#include <chrono>
#include <cstdint>
#include <string>

#include "engine/rig_engine.h"

namespace rigcal::rigcald {

class SystemdNotifier {
 public:
  SystemdNotifier();

  bool available() const { return available_; }
  // The interval at which WatchdogPing must be called, zero when systemd runs
  // no watchdog for this service (half of WatchdogSec=).
  std::chrono::microseconds watchdog_interval() const { return watchdog_interval_; }

  void Ready(const std::string& status);
  void Status(const std::string& status);
  void Reloading();
  void Stopping();
  void WatchdogPing();

 private:
  void Send(const std::string& state);
  bool available_ = false;
  std::chrono::microseconds watchdog_interval_{0};
};

// The engine's loop as the service manager sees it: READY once started,
// STATUS every few seconds, WATCHDOG while some camera delivers frames (a
// stuck rig stops feeding it and is restarted), STOPPING on stop.
class SystemdObserver : public engine::RigEngineObserver {
 public:
  void OnStarted(const std::string& status) override { notifier_.Ready(status); }
  void OnTick(bool delivering) override;
  void OnStatusLine(const std::string& line) override { notifier_.Status(line); }
  void OnStopping() override { notifier_.Stopping(); }

 private:
  SystemdNotifier notifier_;
  int64_t last_ping_ns_ = 0;
};

}  // namespace rigcal::rigcald
