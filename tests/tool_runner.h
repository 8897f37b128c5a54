// Helpers for end-to-end tests that drive the built `vigil` tool: run it and capture exit code
// and output, make a fresh temporary folder, write a small file.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/wait.h>

namespace vigil::testing_tool {

struct Result {
  int exit_code;
  std::string output;  // stdout and stderr
};

/// Runs `vigil <args>` (the binary this build made) in the working directory `cwd` (empty: this
/// process's) and returns its exit code and output.
inline Result VigilIn(const std::string& cwd, const std::string& args) {
  const std::string cd = cwd.empty() ? "" : "cd '" + cwd + "' && ";
  const std::string cmd = cd + std::string(VIGIL_TOOL_PATH) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  EXPECT_NE(pipe, nullptr);
  std::string out;
  std::array<char, 4096> buf{};
  while (pipe != nullptr && std::fgets(buf.data(), buf.size(), pipe) != nullptr) out += buf.data();
  const int status = pipe != nullptr ? pclose(pipe) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// Runs `vigil <args>` (the binary this build made) and returns its exit code and output.
inline Result Vigil(const std::string& args) { return VigilIn("", args); }

/// An empty folder <tmp>/<prefix><name>, removed first if it exists.
inline std::filesystem::path TempDir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / (prefix + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::string WriteFile(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path) << text;
  return path.string();
}

inline bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace vigil::testing_tool
