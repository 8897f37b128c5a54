#include "vigil/vision_options/image_pipeline_options.h"

#include "vigil/core/error.h"
#include "vigil/core/validate.h"

namespace vigil {

void ImagePipelineOptions::Validate(const std::string& where) const {
  render.Validate(where + ".render");
  frontend.Validate(where + ".frontend");
  RequirePositive(pixel_sigma_px, where, "pixel_sigma_px");
}

}  // namespace vigil
