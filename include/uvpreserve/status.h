// Error values: the library never prints and never exits; it returns these.
#pragma once
#include <string>

namespace uvp {

// Matches the CLI's exit codes.
enum class ErrorKind {
  None = 0,
  Usage = 1,          // bad options
  InvalidInput = 2,   // an input cannot be read or is invalid
  Unsupported = 3,    // a feature or required extension we cannot handle
  OutputFailed = 4,   // the output cannot be written
};

struct Status {
  ErrorKind kind = ErrorKind::None;
  std::string message;  // one line: "<file>: <reason>"

  bool ok() const { return kind == ErrorKind::None; }
  explicit operator bool() const { return ok(); }
  static Status success() { return {}; }
  static Status error(ErrorKind k, std::string msg) { return {k, std::move(msg)}; }
};

}  // namespace uvp
