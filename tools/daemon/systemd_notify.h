#pragma once
// The service manager's notification protocol (Type=notify): READY, STATUS
// lines, and WATCHDOG pings. Through libsystemd when it was found at build
// time; without it, or when not started by systemd, every call is a no-op.

#include <chrono>
#include <string>

namespace rigcal::daemon {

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

}  // namespace rigcal::daemon
