// SPDX-License-Identifier: Apache-2.0
#include "util/base64.h"

#include <gtest/gtest.h>

namespace rigcal {
namespace {

TEST(Base64Test, RoundTripsEveryLength) {
  std::string bytes;
  for (int n = 0; n < 40; ++n) {
    auto back = Base64Decode(Base64Encode(bytes));
    ASSERT_TRUE(back.ok()) << n;
    EXPECT_EQ(*back, bytes) << n;
    bytes.push_back(static_cast<char>(n * 37 + 200));
  }
}

TEST(Base64Test, KnownValuesAndBadText) {
  EXPECT_EQ(Base64Encode("rigcal"), "cmlnY2Fs");
  EXPECT_EQ(Base64Encode("ri"), "cmk=");
  EXPECT_EQ(*Base64Decode("cmk="), "ri");
  EXPECT_FALSE(Base64Decode("cmk").ok());
  EXPECT_FALSE(Base64Decode("c!k=").ok());
}

}  // namespace
}  // namespace rigcal
