// Camera image folders (render/image_folder.h): the listing is fixed and the fuzz input is the
// image file, decoded by OpenCV through ImageFolder::Load (what the image pipeline calls). OpenCV
// is not instrumented for coverage, so this target mostly checks that a corrupt or hostile image
// ends in InputError and never in a crash of vigil's code around the decoder.
#include "fuzz_util.h"
#include "vigil/render/image_folder.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vigil;
  const auto dir = fuzz::FreshDir("image") / "cam0";
  fuzz::WriteFile(dir / "data.csv", "#timestamp [ns],filename\n1000,a.png\n");
  fuzz::WriteFile(dir / "data" / "a.png",
                  std::string_view(reinterpret_cast<const char*>(data), size));
  fuzz::ExpectInputErrorOnly([&] {
    const ImageFolder folder(dir.string());
    folder.Load(0);
  });
  return 0;
}
