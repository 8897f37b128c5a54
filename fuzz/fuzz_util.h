// Shared helpers of the libFuzzer targets: each target writes the fuzz input into files of a
// scratch folder (the readers take paths) and calls a reader. InputError is the expected answer
// to bad input and is swallowed; any other exception escapes and libFuzzer reports it as a crash,
// as it does aborts, sanitizer reports, hangs and out-of-memory.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <unistd.h>
#include <vector>

#include "vigil/core/error.h"

namespace vigil::fuzz {

/// A scratch folder unique to this process and target, emptied on every call.
inline std::filesystem::path FreshDir(const char* target) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("vigil_fuzz_" + std::string(target) + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void WriteFile(const std::filesystem::path& path, std::string_view bytes) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<long>(bytes.size()));
}

/// The input cut at every line that is exactly "@@" into up to `parts` pieces (the last piece
/// keeps the rest): how one fuzz input carries the several files of a dataset folder.
inline std::vector<std::string_view> SplitParts(const std::uint8_t* data, std::size_t size,
                                                std::size_t parts) {
  std::string_view rest(reinterpret_cast<const char*>(data), size);
  std::vector<std::string_view> out;
  while (out.size() + 1 < parts) {
    const std::size_t at = rest.find("\n@@\n");
    if (at == std::string_view::npos) break;
    out.push_back(rest.substr(0, at + 1));
    rest.remove_prefix(at + 4);
  }
  out.push_back(rest);
  out.resize(parts);
  return out;
}

/// Runs f, treating InputError as the correct outcome.
template <typename F>
void ExpectInputErrorOnly(F&& f) {
  try {
    f();
  } catch (const InputError&) {
  }
}

}  // namespace vigil::fuzz
