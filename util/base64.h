// SPDX-License-Identifier: Apache-2.0
#pragma once
// Base64 (RFC 4648, with padding, no line breaks) through OpenSSL's
// EVP_EncodeBlock / EVP_DecodeBlock: binary payloads (preview JPEGs,
// Chromium's screenshots) inside one-line JSON.

#include <string>
#include <string_view>

#include "util/expected.h"

namespace rigcal {

std::string Base64Encode(std::string_view bytes);
// An error for text that is not base64 (wrong length or characters).
Expected<std::string> Base64Decode(std::string_view text);

}  // namespace rigcal
