// Test helpers of the render module: scratch folders, the message of an InputError, paths into
// the shared real data (tests skip visibly when it is absent) and small synthetic textures.
#pragma once

#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/core.hpp>
#include <string>

#include "vigil/core/error.h"
#include "vigil/core/error_test_util.h"

namespace vigil::render_test {

/// An empty scratch folder unique to `name` under the system temp folder.
inline std::string FreshDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("vigil_render_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

inline void WriteFile(const std::string& path, const std::string& text) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream(path) << text;
}

/// The InputError message of f(), or "" when it does not throw one.
using ::vigil::test::MessageOf;

inline bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

inline std::string SharedData(const std::string& relative) {
  return std::string(VIGIL_SHARED_DATA_DIR) + "/" + relative;
}

inline bool Exists(const std::string& path) { return std::filesystem::exists(path); }

}  // namespace vigil::render_test
