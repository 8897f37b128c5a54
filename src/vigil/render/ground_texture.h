// Ground texture for the image renderer: a grey image laid on the ground of the world frame N,
// north up, mirror-tiled so that it covers any flight area, sampled in metres with bilinear
// interpolation on a box-filtered pyramid (trilinear between levels) so that a pixel footprint
// larger than a texel does not alias. Sources: the real orthophotos of the shared data (Pix4D,
// USGS) or a procedural texture generated from a seed.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "vigil/vision_options/render_options.h"

namespace vigil {

/// File names of the real textures inside texture_dir, and their texel sizes (shared data README).
inline constexpr const char* kPix4dTextureFile = "pix4d_orthophoto_0p35m.tif";
inline constexpr double kPix4dMetresPerPixel = 0.35;
inline constexpr const char* kUsgsTextureFile = "usgs_hro_colorado_0p15m.tif";
inline constexpr double kUsgsMetresPerPixel = 0.15;

/// A mirror-tiled grey texture on the ground plane. Texel (column i, row j) of the source has its
/// centre at y_N = (i - (W-1)/2)·m, x_N = -(j - (H-1)/2)·m (m = metres per texel): the tile is
/// centred on the origin, columns run east and rows south. Intensities are grey levels 0–255.
class GroundTexture {
 public:
  /// `grey` is a one-channel image (8-bit or float); it is cropped to a multiple of 16 px on each
  /// side (so that every pyramid level halves exactly and stays mirror-consistent).
  GroundTexture(const cv::Mat& grey, double m_per_px, std::string source);

  /// Intensity at the ground point (x_N, y_N), m, of the texture box-filtered to `footprint_m`
  /// (the side of the ground area a pixel sees; <= the texel size means no filtering).
  float Sample(double x_N, double y_N, double footprint_m = 0.0) const;

  /// Same with the footprint given squared (m²): saves a square root per pixel.
  float SampleFootprintSq(double x_N, double y_N, double footprint_sq_m2) const;

  /// Bilinear sample of the full-resolution texture, no filtering.
  float texel(double x_N, double y_N) const { return Sample(x_N, y_N, 0.0); }

  double m_per_px() const { return m_per_px_; }
  int width() const { return levels_.front().texels.cols; }
  int height() const { return levels_.front().texels.rows; }
  int levels() const { return static_cast<int>(levels_.size()); }
  /// "pix4d: <path>", "usgs: <path>", "procedural: seed <s>" or the caller's description.
  const std::string& source() const { return source_; }

 private:
  float SampleLevel(int level, float u, float v) const;

  struct Level {
    cv::Mat texels;                          ///< CV_32F, texels of m_per_px·2^k at level k
    float period_u = 0.0f, period_v = 0.0f;  ///< mirror periods, texels (2·cols, 2·rows)
    float inv_period_u = 0.0f, inv_period_v = 0.0f;
    float scale = 1.0f;  ///< 2^-k: level-0 texels per level-k texel, inverted
  };
  std::vector<Level> levels_;
  double m_per_px_ = 1.0;
  double inv_m_per_px_sq_ = 1.0;
  std::string source_;
};

/// Whether folder `dir` holds one of the real orthophotos (kPix4dTextureFile, kUsgsTextureFile).
bool HasOrthophoto(const std::string& dir);

/// A relative texture folder (the default ../shared/data/textures is the shared data beside the
/// checkout) looked for from the working directory, then from `root` (a tool passes the source
/// tree it was built from): the first that holds an orthophoto; `dir` itself when it is absolute
/// or neither does. So that a seed renders the same images wherever the tool runs.
std::string FindTextureDir(const std::string& dir, const std::string& root);

/// Loads the texture the options choose. texture = "auto" uses the Pix4D orthophoto when its file
/// exists and the procedural texture otherwise; "pix4d" / "usgs" throw InputError naming the file
/// when it is missing or unreadable. Validates the options (where = "texture").
std::shared_ptr<const GroundTexture> LoadGroundTexture(const GroundTextureOptions& options);

/// Reads an orthophoto (8-bit grey, BGR or BGRA): a 4-channel image is cropped to the largest
/// rectangle whose alpha is non-zero everywhere (the no-data border has alpha = 0), then converted
/// to grey. Throws InputError naming the path when the file is missing or unreadable.
cv::Mat ReadOrthophotoGrey(const std::string& path);

/// Largest axis-aligned rectangle of non-zero pixels of an 8-bit one-channel mask.
cv::Rect LargestValidRectangle(const cv::Mat& mask);

/// Procedural ground texture (CV_32F, grey levels, size×size): multi-octave value noise for
/// fields and soil plus random rotated rectangles (fields, buildings, yards) and a few roads,
/// which give corners for feature tracking. Deterministic for a seed.
cv::Mat ProceduralTexture(int size_px, double m_per_px, std::uint64_t seed);

}  // namespace vigil
