// SPDX-License-Identifier: Apache-2.0
#pragma once
// The --web and --web-token options of `rigcal capture` and `rigcal web`.

#include <memory>
#include <string>

#include "web/field_web_server.h"

namespace rigcal::cli {

// Serves the field page on `address` (HOST:PORT) for `source`; `token` may be
// empty on a loopback address. Errors read "--web ...: what".
Expected<std::unique_ptr<web::FieldWebServer>> ServeFieldPage(const std::string& address,
                                                              const std::string& token,
                                                              web::FieldSource* source);

}  // namespace rigcal::cli
