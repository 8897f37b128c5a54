// Trajectory files (io/trajectory_io.h): TUM, EuRoC ground truth and the auto-detecting reader.
#include "fuzz_util.h"
#include "vigil/io/trajectory_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vigil;
  const auto path = fuzz::FreshDir("tum") / "trajectory.txt";
  fuzz::WriteFile(path, std::string_view(reinterpret_cast<const char*>(data), size));
  fuzz::ExpectInputErrorOnly([&] { ReadTum(path.string()); });
  fuzz::ExpectInputErrorOnly([&] { ReadEurocGroundTruth(path.string()); });
  fuzz::ExpectInputErrorOnly([&] { ReadPoseFile(path.string(), TrajectoryFileFormat::kAuto); });
  return 0;
}
