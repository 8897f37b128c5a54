// Test helpers of the io module: scratch folders, files from text, the message of an InputError,
// and paths into the shared real data (tests skip visibly when it is absent).
#pragma once

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "vigil/core/error.h"
#include "vigil/core/error_test_util.h"

namespace vigil::io_test {

/// An empty scratch folder unique to `name` under the system temp folder.
inline std::string FreshDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("vigil_io_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

inline std::string WriteFile(const std::string& path, const std::string& text) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream(path) << text;
  return path;
}

/// The InputError message of f(), or "" when it does not throw one.
using ::vigil::test::MessageOf;

inline std::string SharedData(const std::string& relative) {
  return std::string(VIGIL_SHARED_DATA_DIR) + "/" + relative;
}

inline bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace vigil::io_test
