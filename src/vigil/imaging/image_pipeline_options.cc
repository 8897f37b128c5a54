#include "vigil/imaging/image_pipeline_options.h"

#include "vigil/core/error.h"
#include "vigil/core/validate.h"

namespace vigil {

void ImagePipelineOptions::Validate(const std::string& where) const {
  if (source != "auto" && source != "none" && source != "render" && source != "folder") {
    throw InputError(where + ".source: must be auto, none, render or folder, got '" + source + "'");
  }
  render.Validate(where + ".render");
  frontend.Validate(where + ".frontend");
  RequirePositive(pixel_sigma_px, where, "pixel_sigma_px");
}

}  // namespace vigil
