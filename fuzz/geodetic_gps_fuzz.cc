// Geodetic GPS files (io/geodetic_gps_csv.h; sim.gps.file and a recorded gps0): header-named
// columns, validated fixes.
#include "fuzz_util.h"
#include "vigil/io/geodetic_gps_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vigil;
  const auto path = fuzz::FreshDir("geodetic_gps") / "gps.csv";
  fuzz::WriteFile(path, std::string_view(reinterpret_cast<const char*>(data), size));
  fuzz::ExpectInputErrorOnly([&] {
    IsGeodeticGpsCsv(path.string());
    ReadGeodeticGpsCsv(path.string());
  });
  return 0;
}
