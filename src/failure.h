// Inside the library a failure is thrown as kiln::Failure and turned into a returned kiln::Error at
// the public entry points (bake(), list_devices(), run_bench()): no exception crosses the boundary.
#pragma once

#include <exception>
#include <string>

#include "kiln/kiln.h"

namespace kiln {

class Failure : public std::exception {
 public:
  explicit Failure(Error error) : error_(std::move(error)) {}
  const char* what() const noexcept override { return error_.message.c_str(); }
  const Error& error() const { return error_; }

 private:
  Error error_;
};

[[noreturn]] inline void fail(ErrorCode code, std::string file, std::string message) {
  throw Failure(Error{code, std::move(file), std::move(message)});
}

}  // namespace kiln
