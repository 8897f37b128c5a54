// Run folders (io/run_io.h; what `vigil report` reads). The input holds the folder's files
// separated by "@@" lines, in the order of kFiles; an empty piece means the file is absent. Both
// readers (whole and decimated) are run.
#include "fuzz_util.h"
#include "vigil/io/run_io.h"

namespace {
constexpr const char* kFiles[] = {"metrics.json", "resolved_config.yaml", "estimate.csv",
                                  "truth.csv",    "updates.csv",          "errors.csv",
                                  "integrity.csv"};
constexpr std::size_t kNumFiles = sizeof(kFiles) / sizeof(kFiles[0]);
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vigil;
  const auto dir = fuzz::FreshDir("run_folder");
  const auto parts = fuzz::SplitParts(data, size, kNumFiles);
  for (std::size_t i = 0; i < kNumFiles; ++i) {
    if (!parts[i].empty()) fuzz::WriteFile(dir / kFiles[i], parts[i]);
  }
  fuzz::ExpectInputErrorOnly([&] { ReadRunFolder(dir.string()); });
  fuzz::ExpectInputErrorOnly([&] { ReadRunFolderDecimated(dir.string(), 3); });
  return 0;
}
