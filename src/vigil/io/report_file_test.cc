#include "vigil/io/report_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "vigil/core/error.h"

namespace vigil {
namespace {

TEST(ReportFile, WritesThePageThatBuildReportHtmlBuilds) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "vigil_report_file_test.html";
  WriteReport({}, ReportOptions{}, path.string());
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), BuildReportHtml({}, ReportOptions{}));
  std::filesystem::remove(path);
}

TEST(ReportFile, AnUnwritablePathThrowsInputErrorNamingIt) {
  try {
    WriteReport({}, ReportOptions{}, "/nonexistent-vigil-dir/report.html");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-vigil-dir/report.html"), std::string::npos);
  }
}

}  // namespace
}  // namespace vigil
