// The message of the InputError a piece of code throws, for tests that check what bad input is
// told ("" when nothing is thrown).
#pragma once

#include <functional>
#include <string>

#include "vigil/core/error.h"

namespace vigil::test {

inline std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace vigil::test
