// The YAML run configuration (io/config_yaml.h), also as a --set assignment.
#include "fuzz_util.h"
#include "vigil/io/config_yaml.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vigil;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto path = fuzz::FreshDir("config") / "config.yaml";
  fuzz::WriteFile(path, text);
  fuzz::ExpectInputErrorOnly([&] { LoadConfig({path.string()}, {}); });
  if (size < 256 && text.find('\n') == std::string_view::npos) {
    fuzz::ExpectInputErrorOnly([&] { LoadConfig({}, {std::string(text)}); });
  }
  return 0;
}
