#include "vigil/core/error.h"

#include <cstdio>
#include <cstdlib>

namespace vigil {

void CheckFailed(const char* expr, const char* file, int line, const char* msg) {
  // The one place the library writes to stderr: an internal invariant is broken and the process
  // must stop with the location, like assert().
  std::fprintf(stderr, "vigil internal error: %s:%d: check '%s' failed: %s\n", file, line, expr,
               msg);
  std::abort();
}

}  // namespace vigil
