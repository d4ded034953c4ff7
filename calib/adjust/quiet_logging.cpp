// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/quiet_logging.h"

#include <glog/logging.h>

#include <mutex>

namespace rigcal {

void QuietCeresLogging() {
  static std::once_flag once;
  std::call_once(once, [] {
    FLAGS_minloglevel = google::GLOG_FATAL;
    FLAGS_logtostderr = true;  // and no log files in /tmp
  });
}

}  // namespace rigcal
