#include "vigil/io/csv.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "vigil/core/error.h"

namespace vigil {
namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> Split(const std::string& line, Separator sep) {
  std::vector<std::string> out;
  if (sep == Separator::kWhitespace) {
    std::istringstream is(line);
    std::string f;
    while (is >> f) out.push_back(f);
    return out;
  }
  std::string field;
  std::istringstream is(line);
  while (std::getline(is, field, ',')) out.push_back(Trim(field));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

}  // namespace

Table Table::Read(const std::string& path, const TableReadOptions& options) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  Table t;
  t.path_ = path;
  t.columns_ = options.expected_columns;
  std::string raw;
  std::string last_comment;
  int line_no = 0;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string line = Trim(raw);
    if (line.empty()) continue;
    if (line[0] == '#') {
      if (t.rows_.empty()) last_comment = line.substr(1);
      continue;
    }
    std::vector<std::string> fields = Split(line, options.separator);
    if (t.columns_ < 0) t.columns_ = static_cast<int>(fields.size());
    if (static_cast<int>(fields.size()) != t.columns_) {
      throw InputError(path + ":" + std::to_string(line_no) + ": expected " +
                       std::to_string(t.columns_) + " columns, found " +
                       std::to_string(fields.size()) + " (truncated or malformed line?)");
    }
    t.rows_.push_back(std::move(fields));
    t.lines_.push_back(line_no);
  }
  if (in.bad()) throw InputError(path + ": read error");
  if (!last_comment.empty()) t.header_ = Split(Trim(last_comment), options.separator);
  if (t.rows_.empty()) throw InputError(path + ": no data rows");
  return t;
}

std::string Table::Where(std::size_t row) const {
  return path_ + ":" + std::to_string(lines_[row]);
}

const std::string& Table::Text(std::size_t row, int column) const {
  if (row >= rows_.size()) {
    throw InputError(path_ + ": row " + std::to_string(row + 1) + " requested, the table has " +
                     std::to_string(rows_.size()));
  }
  if (column < 0 || column >= columns_) {
    throw InputError(Where(row) + ": column " + std::to_string(column + 1) +
                     " requested, the table has " + std::to_string(columns_));
  }
  return rows_[row][static_cast<std::size_t>(column)];
}

double Table::Double(std::size_t row, int column) const {
  const std::string& f = Text(row, column);
  double value = 0.0;
  const char* begin = f.data();
  const char* end = f.data() + f.size();
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (f.empty() || ec != std::errc() || ptr != end) {
    throw InputError(Where(row) + ": column " + std::to_string(column + 1) + ": '" + f +
                     "' is not a number");
  }
  if (!std::isfinite(value)) {
    throw InputError(Where(row) + ": column " + std::to_string(column + 1) +
                     ": non-finite value '" + f + "'");
  }
  return value;
}

std::int64_t Table::Int64(std::size_t row, int column) const {
  const std::string& f = Text(row, column);
  std::int64_t value = 0;
  const char* end = f.data() + f.size();
  const auto [ptr, ec] = std::from_chars(f.data(), end, value);
  if (f.empty() || ec != std::errc() || ptr != end) {
    throw InputError(Where(row) + ": column " + std::to_string(column + 1) + ": '" + f +
                     "' is not an integer timestamp");
  }
  return value;
}

void RequireStrictlyIncreasing(const Table& table, const std::vector<std::int64_t>& t_ns) {
  for (std::size_t i = 1; i < t_ns.size(); ++i) {
    if (t_ns[i] <= t_ns[i - 1]) {
      throw InputError(table.Where(i) + ": timestamp " + std::to_string(t_ns[i]) +
                       (t_ns[i] == t_ns[i - 1] ? " duplicates" : " goes back from") +
                       " the previous row's (line " + std::to_string(table.line(i - 1)) + ")");
    }
  }
}

}  // namespace vigil
