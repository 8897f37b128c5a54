#include "vigil/io/csv.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "vigil/core/error.h"
#include "vigil/core/error_test_util.h"

namespace vigil {
namespace {

std::string WriteTemp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "vigil_csv_test";
  std::filesystem::create_directories(dir);
  std::string path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

using test::MessageOf;

TEST(Table, ReadsHeaderAndExactTimestamps) {
  const auto path = WriteTemp("ok.csv",
                              "#timestamp [ns],a,b\n1403715273262142976,1.5,-2\n"
                              "1403715273267142912,2.5,3e-3\n");
  const Table t = Table::Read(path);
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_EQ(t.header().size(), 3u);
  EXPECT_EQ(t.Int64(0, 0), 1403715273262142976LL);
  EXPECT_DOUBLE_EQ(t.Double(1, 2), 3e-3);
}

TEST(Table, TruncatedLineNamesFileAndLine) {
  const auto path = WriteTemp("trunc.csv", "#t,a,b\n1,2,3\n2,3\n");
  const std::string msg = MessageOf([&] { Table::Read(path); });
  EXPECT_NE(msg.find("trunc.csv:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected 3 columns"), std::string::npos) << msg;
}

TEST(Table, NonNumberAndNonFiniteAreRejectedWithColumn) {
  const auto path = WriteTemp("bad.csv", "1,2,x\n2,nan,3\n");
  const Table t = Table::Read(path);
  EXPECT_NE(MessageOf([&] { t.Double(0, 2); }).find("bad.csv:1: column 3"), std::string::npos);
  EXPECT_NE(MessageOf([&] { t.Double(1, 1); }).find("non-finite"), std::string::npos);
}

TEST(Table, FieldOutsideTheTableIsInputErrorNotUndefined) {
  const std::string path = WriteTemp("short.csv", "1,2\n3,4\n");
  const Table t = Table::Read(path);
  EXPECT_EQ(t.Text(1, 1), "4");
  EXPECT_NE(MessageOf([&] { t.Text(0, 2); }).find("short.csv:1: column 3"), std::string::npos);
  EXPECT_NE(MessageOf([&] { t.Double(0, -1); }).find("column 0"), std::string::npos);
  EXPECT_NE(MessageOf([&] { t.Int64(2, 0); }).find("row 3"), std::string::npos);
}

TEST(Table, MissingFileIsInputError) {
  EXPECT_NE(MessageOf([] { Table::Read("/nonexistent/vigil.csv"); }).find("cannot open"),
            std::string::npos);
}

TEST(Table, DuplicateAndBackwardTimestampsAreNamed) {
  const auto path = WriteTemp("dup.csv", "10,0\n20,0\n20,0\n");
  const Table t = Table::Read(path);
  std::vector<std::int64_t> ts{t.Int64(0, 0), t.Int64(1, 0), t.Int64(2, 0)};
  const std::string msg = MessageOf([&] { RequireStrictlyIncreasing(t, ts); });
  EXPECT_NE(msg.find("dup.csv:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("duplicates"), std::string::npos) << msg;
}

TEST(Table, WhitespaceSeparatedTum) {
  const auto path = WriteTemp("t.tum", "# timestamp tx ty tz qx qy qz qw\n0.0 1 2 3 0 0 0 1\n");
  const Table t = Table::Read(path, {Separator::kWhitespace, 8});
  EXPECT_EQ(t.columns(), 8);
  EXPECT_DOUBLE_EQ(t.Double(0, 3), 3.0);
}

}  // namespace
}  // namespace vigil
