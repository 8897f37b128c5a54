// Kalibr / EuRoC camera calibration (io/camera_yaml.h), and the camera it configures.
#include "fuzz_util.h"
#include "vigil/io/camera_yaml.h"
#include "vigil/sensors/camera.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vigil;
  const auto path = fuzz::FreshDir("camera_yaml") / "sensor.yaml";
  fuzz::WriteFile(path, std::string_view(reinterpret_cast<const char*>(data), size));
  fuzz::ExpectInputErrorOnly([&] { ReadEurocCameraYaml(path.string()); });
  return 0;
}
