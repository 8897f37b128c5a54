// CSV / whitespace tables (io/csv.h): every field through every typed accessor.
#include "fuzz_util.h"
#include "vigil/io/csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vigil;
  const auto path = fuzz::FreshDir("csv") / "table.csv";
  fuzz::WriteFile(path, std::string_view(reinterpret_cast<const char*>(data), size));
  for (const Separator sep : {Separator::kComma, Separator::kWhitespace}) {
    fuzz::ExpectInputErrorOnly([&] {
      const Table t = Table::Read(path.string(), {sep, -1});
      for (std::size_t r = 0; r < t.rows(); ++r) {
        for (int c = 0; c <= t.columns(); ++c) {  // one past the end: must throw, not overflow
          fuzz::ExpectInputErrorOnly([&] { t.Double(r, c); });
          fuzz::ExpectInputErrorOnly([&] { t.Int64(r, c); });
        }
      }
      if (t.rows() > 1) {
        std::vector<std::int64_t> ts;
        for (std::size_t r = 0; r < t.rows(); ++r) {
          try {
            ts.push_back(t.Int64(r, 0));
          } catch (const InputError&) {
            ts.push_back(0);
          }
        }
        RequireStrictlyIncreasing(t, ts);
      }
    });
  }
  return 0;
}
