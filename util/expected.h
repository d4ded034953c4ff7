// SPDX-License-Identifier: Apache-2.0
#pragma once
// A value or a one-line error message, for functions whose failure is part of
// their contract (bad input files, devices that went away). The message is
// meant for a person: it says what is wrong and where ("field.csv:12: ...").

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace rigcal {

struct Error {
  std::string message;
  // errno where a system call failed; negative: one of rigcal's own codes
  // below; else 0.
  int code = 0;
};

// The caller's options do not fit the data they were given (a master camera
// that is not one of the cameras): a usage error, not a failure of the data.
inline constexpr int kErrorInvalidOptions = -1;

inline Error MakeError(std::string message, int code = 0) {
  return Error{std::move(message), code};
}

template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : storage_(std::in_place_index<0>, std::move(value)) {}      // NOLINT
  Expected(Error error) : storage_(std::in_place_index<1>, std::move(error)) {}  // NOLINT

  bool ok() const { return storage_.index() == 0; }
  explicit operator bool() const { return ok(); }

  const T& value() const& {
    assert(ok());
    return std::get<0>(storage_);
  }
  T& value() & {
    assert(ok());
    return std::get<0>(storage_);
  }
  T&& value() && {
    assert(ok());
    return std::get<0>(std::move(storage_));
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

  const std::string& error() const {
    assert(!ok());
    return std::get<1>(storage_).message;
  }
  // The errno behind the error, 0 when none.
  int error_code() const {
    assert(!ok());
    return std::get<1>(storage_).code;
  }
  // The whole error (message and code), to pass on as another Expected's:
  // `if (!x.ok()) return x.failure();`.
  const Error& failure() const {
    assert(!ok());
    return std::get<1>(storage_);
  }

 private:
  std::variant<T, Error> storage_;
};

// For operations that return nothing on success.
struct Ok {};
using Status = Expected<Ok>;
inline Status OkStatus() { return Ok{}; }

}  // namespace rigcal
