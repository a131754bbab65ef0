// Inside the library a failure is thrown as kiln::Failure and turned into a returned kiln::Error at
// the public entry points (bake(), list_devices(), run_bench()): no exception crosses the boundary.
#pragma once

#include <exception>
#include <expected>
#include <new>
#include <string>
#include <string_view>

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

// Runs `body` at a public entry point and returns its value, or the Error of what it threw: a Failure as
// it is, running out of memory as an input error ending in `out_of_memory_advice` (what to make smaller),
// anything else as an internal error.
template <class F>
auto guarded(F&& body, std::string_view out_of_memory_advice) -> std::expected<decltype(body()), Error> {
  try {
    return body();
  } catch (const Failure& f) {
    return std::unexpected(f.error());
  } catch (const std::bad_alloc&) {
    return std::unexpected(Error{ErrorCode::input, "", "out of memory; " + std::string(out_of_memory_advice)});
  } catch (const std::exception& e) {
    return std::unexpected(Error{ErrorCode::internal, "", std::string("unexpected failure: ") + e.what()});
  }
}

}  // namespace kiln
