// Helpers shared by the readers and writers of the io module (internal to vigil_io): exact
// decimal-seconds parsing, round-trip number formatting, quaternion checks, header checks and
// file writing that reports failures as InputError.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "vigil/core/time.h"
#include "vigil/io/csv.h"

namespace vigil::io_detail {

/// Shortest text that reads back to the same double ("nan", "inf", "-inf" for non-finite values).
std::string Num(double x);

/// Exact nanoseconds of a time written in decimal seconds ("552.45988", "-1.5"); more than nine
/// decimals are rounded. Other forms ("1e3") go through a double. Throws InputError naming
/// `where` (file:line) and the column.
TimeNs ParseSecondsToNs(const std::string& text, const std::string& where, int column);

/// Seconds with exactly nine decimals, exact for every TimeNs ("-0.000000001").
std::string SecondsText(TimeNs t_ns);

/// A double that may be "nan", "inf" or "-inf" (for fields where those are meaningful).
double DoubleOrNonFinite(const Table& table, std::size_t row, int column);

/// Checks |q| within 1e-3 of 1 and returns q normalized; throws InputError naming `where`.
Eigen::Quaterniond CheckedUnitQuaternion(double w, double x, double y, double z,
                                         const std::string& where);

/// Throws InputError unless the table's header equals `expected` (names the file).
void RequireHeader(const Table& table, const std::vector<std::string>& expected);

/// "#a,b,c" for a header row.
std::string HeaderLine(const std::vector<std::string>& columns);

/// First line that is neither empty nor a '#' comment ("" when there is none). Throws InputError
/// when the file cannot be opened.
std::string FirstDataLine(const std::string& path);

/// An output file that throws InputError naming the path when it cannot be opened or written.
class OutputFile {
 public:
  explicit OutputFile(const std::string& path);
  std::ofstream& stream() { return out_; }
  /// Flushes and checks the stream; call once everything is written.
  void Close();

 private:
  std::string path_;
  std::ofstream out_;
};

/// Creates a folder and its parents; throws InputError naming it on failure.
void CreateFolder(const std::string& dir);

/// Velocity by central differences of positions (one-sided at the ends; zero for one sample).
std::vector<Eigen::Vector3d> CentralDifferenceVelocity(const std::vector<TimeNs>& t_ns,
                                                       const std::vector<Eigen::Vector3d>& p);

}  // namespace vigil::io_detail
