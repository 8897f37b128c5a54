// Strict reader for text tables: EuRoC/ASL sensor CSVs, vigil's own outputs and TUM-style
// whitespace-separated trajectories. Every problem (missing file, wrong column count, a field that
// is not a number, NaN or infinity) throws InputError naming the file, the line and the column.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace vigil {

enum class Separator { kComma, kWhitespace };

struct TableReadOptions {
  Separator separator = Separator::kComma;
  int expected_columns = -1;  ///< -1: the first data row sets the count; every row must match
};

/// A table of fields kept as text, with typed, checked accessors. Comment lines start with '#';
/// the last comment line before the first data row is kept as the header. Empty lines are
/// skipped.
class Table {
 public:
  static Table Read(const std::string& path, const TableReadOptions& options = {});

  const std::string& path() const { return path_; }
  const std::vector<std::string>& header() const { return header_; }
  std::size_t rows() const { return rows_.size(); }
  int columns() const { return columns_; }
  int line(std::size_t row) const { return lines_[row]; }

  /// A finite double; throws InputError "<path>:<line>: column <c>: ..." otherwise.
  double Double(std::size_t row, int column) const;
  /// An exact 64-bit integer (nanosecond timestamps do not survive a double).
  std::int64_t Int64(std::size_t row, int column) const;
  /// The field as text; throws InputError for a row or column outside the table.
  const std::string& Text(std::size_t row, int column) const;

  /// "<path>:<line>" for messages about a row.
  std::string Where(std::size_t row) const;

 private:
  std::string path_;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<int> lines_;
  int columns_ = 0;
};

/// Throws InputError when timestamps are not strictly increasing (names both lines).
void RequireStrictlyIncreasing(const Table& table, const std::vector<std::int64_t>& t_ns);

}  // namespace vigil
