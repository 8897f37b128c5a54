// The project's failure kinds (style.md §4): bad user input throws InputError with a message that
// names what and where; a broken internal invariant aborts through VIGIL_CHECK with file and line.
// Expected numerical outcomes are return values, never exceptions.
#pragma once

#include <stdexcept>
#include <string>

namespace vigil {

/// Bad input from a user: a file, a config key or value, a command-line argument.
/// The message names the file, line or field, so that it can be shown as it is.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

[[noreturn]] void CheckFailed(const char* expr, const char* file, int line, const char* msg);

}  // namespace vigil

/// Internal invariant: aborts with file and line when broken (never for user input).
#define VIGIL_CHECK(cond, msg)                                         \
  do {                                                                 \
    if (!(cond)) ::vigil::CheckFailed(#cond, __FILE__, __LINE__, msg); \
  } while (false)
