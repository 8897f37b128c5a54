#include "vigil/io/io_util.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <limits>
#include <system_error>

#include "vigil/core/error.h"

namespace vigil::io_detail {

std::string Num(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return fmt::format("{}", x);  // fmt's default is the shortest round-trip form
}

TimeNs ParseSecondsToNs(const std::string& text, const std::string& where, int column) {
  const auto fail = [&](const std::string& why) -> TimeNs {
    throw InputError(where + ": column " + std::to_string(column + 1) + ": '" + text + "' " + why);
  };
  std::size_t i = 0;
  const bool negative = !text.empty() && text[0] == '-';
  if (negative) ++i;
  const std::size_t int_begin = i;
  while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) ++i;
  const std::size_t int_end = i;
  std::size_t frac_begin = i, frac_end = i;
  if (i < text.size() && text[i] == '.') {
    frac_begin = ++i;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) ++i;
    frac_end = i;
  }
  const bool plain_decimal = i == text.size() && (int_end > int_begin || frac_end > frac_begin);
  if (!plain_decimal) {
    // Exponent or other forms: accept any finite number, rounded to the nearest nanosecond.
    double t_s = 0.0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), t_s);
    if (text.empty() || ec != std::errc() || ptr != text.data() + text.size()) {
      return fail("is not a time in seconds");
    }
    if (!(std::abs(t_s) <= kMaxSeconds)) return fail("is not a finite time within ±1e9 s");
    return FromSeconds(t_s);
  }
  std::int64_t seconds = 0;
  for (std::size_t k = int_begin; k < int_end; ++k) {
    seconds = seconds * 10 + (text[k] - '0');
    if (seconds > 9'000'000'000LL) return fail("is out of the nanosecond time range");
  }
  std::int64_t frac_ns = 0;
  std::int64_t scale = 100'000'000;
  for (std::size_t k = frac_begin; k < frac_end && scale > 0; ++k, scale /= 10) {
    frac_ns += (text[k] - '0') * scale;
  }
  if (frac_end - frac_begin > 9 && text[frac_begin + 9] >= '5') ++frac_ns;  // round half up
  const std::int64_t t_ns = seconds * kNsPerSecond + frac_ns;
  return negative ? -t_ns : t_ns;
}

std::string SecondsText(TimeNs t_ns) {
  const bool negative = t_ns < 0;
  // Work on the magnitude in unsigned arithmetic so that the most negative value also works.
  const std::uint64_t mag =
      negative ? 0 - static_cast<std::uint64_t>(t_ns) : static_cast<std::uint64_t>(t_ns);
  return fmt::format("{}{}.{:09d}", negative ? "-" : "", mag / 1'000'000'000ULL,
                     mag % 1'000'000'000ULL);
}

double DoubleOrNonFinite(const Table& table, std::size_t row, int column) {
  const std::string& f = table.Text(row, column);
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), value);
  if (f.empty() || ec != std::errc() || ptr != f.data() + f.size()) {
    throw InputError(table.Where(row) + ": column " + std::to_string(column + 1) + ": '" + f +
                     "' is not a number");
  }
  return value;
}

Eigen::Quaterniond CheckedUnitQuaternion(double w, double x, double y, double z,
                                         const std::string& where) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (!(std::abs(norm - 1.0) <= 1e-3)) {
    throw InputError(where + ": quaternion norm " + fmt::format("{:.6g}", norm) +
                     " is not 1 (tolerance 1e-3)" +
                     (norm < 1e-6 ? "; a zero quaternion is not a rotation" : ""));
  }
  // Leave an already-unit quaternion bit for bit as written, so that our own files round-trip.
  if (norm != 1.0) q.normalize();
  return q;
}

std::string HeaderLine(const std::vector<std::string>& columns) {
  return "#" + fmt::format("{}", fmt::join(columns, ","));
}

void RequireHeader(const Table& table, const std::vector<std::string>& expected) {
  if (table.header() != expected) {
    throw InputError(table.path() + ": unexpected header '" +
                     fmt::format("{}", fmt::join(table.header(), ",")) + "'; expected '" +
                     fmt::format("{}", fmt::join(expected, ",")) + "'");
  }
}

std::string FirstDataLine(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::string line;
  while (std::getline(in, line)) {
    const auto b = line.find_first_not_of(" \t\r\n");
    if (b == std::string::npos || line[b] == '#') continue;
    return line.substr(b);
  }
  return "";
}

OutputFile::OutputFile(const std::string& path) : path_(path), out_(path) {
  if (!out_) throw InputError(path + ": cannot open file for writing");
}

void OutputFile::Close() {
  out_.flush();
  if (!out_) throw InputError(path_ + ": write failed");
  out_.close();
}

void CreateFolder(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir + ": cannot create folder: " + ec.message());
}

std::vector<Eigen::Vector3d> CentralDifferenceVelocity(const std::vector<TimeNs>& t_ns,
                                                       const std::vector<Eigen::Vector3d>& p) {
  VIGIL_CHECK(t_ns.size() == p.size(), "one time per position");
  const std::size_t n = p.size();
  std::vector<Eigen::Vector3d> v(n, Eigen::Vector3d::Zero());
  if (n < 2) return v;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i == 0 ? 0 : i - 1;
    const std::size_t b = i + 1 == n ? n - 1 : i + 1;
    v[i] = (p[b] - p[a]) / ToSeconds(t_ns[b] - t_ns[a]);
  }
  return v;
}

}  // namespace vigil::io_detail
