// SPDX-License-Identifier: Apache-2.0
#include "tools/rigcald/systemd_notify.h"

#include <cstdlib>

#if RIGCAL_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace rigcal::rigcald {

SystemdNotifier::SystemdNotifier() {
#if RIGCAL_HAVE_SYSTEMD
  available_ = std::getenv("NOTIFY_SOCKET") != nullptr;
  uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) {
    watchdog_interval_ = std::chrono::microseconds(usec / 2);
  }
#endif
}

void SystemdNotifier::Send(const std::string& state) {
#if RIGCAL_HAVE_SYSTEMD
  if (available_) sd_notify(0, state.c_str());
#else
  (void)state;
#endif
}

void SystemdNotifier::Ready(const std::string& status) { Send("READY=1\nSTATUS=" + status); }
void SystemdNotifier::Status(const std::string& status) { Send("STATUS=" + status); }
void SystemdNotifier::Reloading() { Send("RELOADING=1"); }
void SystemdNotifier::Stopping() { Send("STOPPING=1"); }
void SystemdNotifier::WatchdogPing() { Send("WATCHDOG=1"); }

void SystemdObserver::OnTick(bool delivering) {
  const int64_t interval_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(notifier_.watchdog_interval()).count();
  if (!delivering || interval_ns <= 0) return;
  const int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::steady_clock::now().time_since_epoch())
                             .count();
  if (now_ns - last_ping_ns_ < interval_ns) return;
  last_ping_ns_ = now_ns;
  notifier_.WatchdogPing();
}

}  // namespace rigcal::rigcald
