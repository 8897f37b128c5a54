// How a computation over independent items is executed, chosen by the caller: the core library
// runs them one after the other (SerialForEach) and starts no threads; runtime/parallel.h (in
// vigil_io) gives a ForEachIndex on threads.
#pragma once

#include <cstddef>
#include <functional>

namespace vigil {

/// Calls body(i) once for every i in [0, count); may call them concurrently and in any order,
/// and rethrows the first exception a body threw once all calls have returned.
using ForEachIndex =
    std::function<void(std::size_t count, const std::function<void(std::size_t)>& body)>;

/// body(0), body(1), … on the calling thread; an exception stops at the index that threw.
inline void SerialForEach(std::size_t count, const std::function<void(std::size_t)>& body) {
  for (std::size_t i = 0; i < count; ++i) body(i);
}

}  // namespace vigil
