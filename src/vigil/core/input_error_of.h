// Test helper: the message of the InputError a call throws. Header-only; used by tests.
#pragma once

#include <string>

#include "vigil/core/error.h"

namespace vigil {

/// The what() of the InputError that f() throws, or "" when it throws none.
template <class F>
std::string InputErrorOf(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace vigil
