// EuRoC/ASL dataset folders (io/euroc.h). The input holds the folder's files separated by "@@"
// lines, in the order of kFiles; an empty piece means the file is absent.
#include "fuzz_util.h"
#include "vigil/io/euroc.h"

namespace {
constexpr const char* kFiles[] = {
    "imu0/data.csv", "imu0/sensor.yaml", "gps0/data.csv",    "state_groundtruth_estimate0/data.csv",
    "vigil.yaml",    "cam0/sensor.yaml", "cam0/features.csv"};
constexpr std::size_t kNumFiles = sizeof(kFiles) / sizeof(kFiles[0]);
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vigil;
  const auto dir = fuzz::FreshDir("euroc");
  const auto parts = fuzz::SplitParts(data, size, kNumFiles);
  for (std::size_t i = 0; i < kNumFiles; ++i) {
    if (!parts[i].empty()) fuzz::WriteFile(dir / "mav0" / kFiles[i], parts[i]);
  }
  fuzz::ExpectInputErrorOnly([&] { ReadAslDataset(dir.string()); });
  return 0;
}
