#include "vigil/render/ground_texture.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vigil/core/error.h"
#include "vigil/core/random.h"
#include "vigil/core/units.h"
#include "vigil/core/validate.h"
#include "vigil/render/noise.h"

namespace vigil {
namespace {

constexpr int kPyramidMultiple = 16;  // crop to this so that 5 levels halve exactly
constexpr int kMaxLevels = 5;

// Mirror fold of a continuous texel coordinate into [-0.5, n - 0.5]: the mirrored, tiled texture
// is symmetric about -0.5 and periodic with 2n, and so is its bilinear interpolant.
inline float Fold(float s, float period, float inv_period) {
  float r = s + 0.5f;
  r -= period * std::floor(r * inv_period);
  const float n = 0.5f * period;
  if (r > n) r = period - r;
  return r - 0.5f;
}

// log2 of a positive float to about 1e-3: exponent plus a quadratic fit of log2 on the mantissa
// in [1, 2) (exact at 1 and 2). Only the blend between pyramid levels uses it.
inline float FastLog2(float x) {
  int exponent = 0;
  const float m = std::frexp(x, &exponent) * 2.0f;  // m in [1, 2)
  return static_cast<float>(exponent - 1) + (m - 1.0f) * (1.3465557f - 0.3465557f * (m - 1.0f));
}

}  // namespace

GroundTexture::GroundTexture(const cv::Mat& grey, double m_per_px, std::string source)
    : m_per_px_(m_per_px), source_(std::move(source)) {
  VIGIL_CHECK(grey.channels() == 1, "GroundTexture needs a one-channel image");
  VIGIL_CHECK(m_per_px > 0.0, "GroundTexture needs a positive texel size");
  const int w = grey.cols / kPyramidMultiple * kPyramidMultiple;
  const int h = grey.rows / kPyramidMultiple * kPyramidMultiple;
  VIGIL_CHECK(w > 0 && h > 0, "GroundTexture needs at least 16x16 texels");
  // Centred crop: the dropped rows/columns are split between both sides.
  const cv::Rect crop((grey.cols - w) / 2, (grey.rows - h) / 2, w, h);
  cv::Mat level0;
  grey(crop).convertTo(level0, CV_32F);
  std::vector<cv::Mat> pyramid = {level0};
  // Each level is the 2×2 box average of the previous one. With even sizes the pairs never
  // straddle a mirror edge, so every level is itself the mirror tiling of its tile.
  while (static_cast<int>(pyramid.size()) < kMaxLevels && pyramid.back().cols % 2 == 0 &&
         pyramid.back().rows % 2 == 0 && pyramid.back().cols >= 4 && pyramid.back().rows >= 4) {
    cv::Mat next;
    cv::resize(pyramid.back(), next, cv::Size(pyramid.back().cols / 2, pyramid.back().rows / 2), 0,
               0, cv::INTER_AREA);
    pyramid.push_back(next);
  }
  for (const cv::Mat& texels : pyramid) {
    Level level;
    level.scale = std::ldexp(1.0f, -static_cast<int>(levels_.size()));
    level.texels = texels;
    level.period_u = 2.0f * static_cast<float>(texels.cols);
    level.period_v = 2.0f * static_cast<float>(texels.rows);
    level.inv_period_u = 1.0f / level.period_u;
    level.inv_period_v = 1.0f / level.period_v;
    levels_.push_back(level);
  }
  inv_m_per_px_sq_ = 1.0 / (m_per_px_ * m_per_px_);
}

float GroundTexture::SampleLevel(int level, float u, float v) const {
  const Level& l = levels_[static_cast<std::size_t>(level)];
  const cv::Mat& t = l.texels;
  const float fu = Fold(u, l.period_u, l.inv_period_u);
  const float fv = Fold(v, l.period_v, l.inv_period_v);
  const float u0f = std::floor(fu);
  const float v0f = std::floor(fv);
  const float au = fu - u0f;
  const float av = fv - v0f;
  const int u0 = std::max(static_cast<int>(u0f), 0);
  const int v0 = std::max(static_cast<int>(v0f), 0);
  const int u1 = std::min(static_cast<int>(u0f) + 1, t.cols - 1);
  const int v1 = std::min(static_cast<int>(v0f) + 1, t.rows - 1);
  const float* r0 = t.ptr<float>(v0);
  const float* r1 = t.ptr<float>(v1);
  const float top = r0[u0] + au * (r0[u1] - r0[u0]);
  const float bottom = r1[u0] + au * (r1[u1] - r1[u0]);
  return top + av * (bottom - top);
}

float GroundTexture::Sample(double x_N, double y_N, double footprint_m) const {
  return SampleFootprintSq(x_N, y_N, footprint_m * footprint_m);
}

float GroundTexture::SampleFootprintSq(double x_N, double y_N, double footprint_sq_m2) const {
  // Texel coordinates of level 0 (columns east, rows south, tile centred on the origin).
  const double inv = 1.0 / m_per_px_;
  const float u0 = static_cast<float>(y_N * inv + 0.5 * (width() - 1));
  const float v0 = static_cast<float>(-x_N * inv + 0.5 * (height() - 1));
  const auto ratio_sq = static_cast<float>(footprint_sq_m2 * inv_m_per_px_sq_);
  if (!(ratio_sq > 1.0f)) return SampleLevel(0, u0, v0);
  const float top = static_cast<float>(levels() - 1);
  const float lod = std::isfinite(ratio_sq) ? std::min(0.5f * FastLog2(ratio_sq), top) : top;
  const int k = static_cast<int>(lod);
  // Level k texel (centres at 2^k·i + (2^k - 1)/2 of level 0).
  auto at_level = [&](int level) {
    const float s = levels_[static_cast<std::size_t>(level)].scale;
    return SampleLevel(level, (u0 + 0.5f) * s - 0.5f, (v0 + 0.5f) * s - 0.5f);
  };
  const float a = at_level(k);
  const float frac = lod - static_cast<float>(k);
  if (k + 1 >= levels() || frac == 0.0f) return a;
  return a + frac * (at_level(k + 1) - a);
}

cv::Rect LargestValidRectangle(const cv::Mat& mask) {
  VIGIL_CHECK(mask.type() == CV_8UC1, "LargestValidRectangle needs an 8-bit one-channel mask");
  // Row by row, the heights of the columns of valid pixels ending at that row; the largest
  // rectangle under each histogram (monotonic stack) is the largest valid rectangle.
  std::vector<int> heights(static_cast<std::size_t>(mask.cols) + 1, 0);
  std::vector<int> stack;
  cv::Rect best;
  long best_area = 0;
  for (int r = 0; r < mask.rows; ++r) {
    const unsigned char* row = mask.ptr<unsigned char>(r);
    for (int c = 0; c < mask.cols; ++c) {
      heights[static_cast<std::size_t>(c)] = row[c] ? heights[static_cast<std::size_t>(c)] + 1 : 0;
    }
    stack.clear();
    for (int c = 0; c <= mask.cols; ++c) {
      const int h = heights[static_cast<std::size_t>(c)];  // heights[cols] stays 0: a sentinel
      while (!stack.empty() && heights[static_cast<std::size_t>(stack.back())] >= h) {
        const int top = heights[static_cast<std::size_t>(stack.back())];
        stack.pop_back();
        const int left = stack.empty() ? 0 : stack.back() + 1;
        const long area = static_cast<long>(top) * (c - left);
        if (area > best_area) {
          best_area = area;
          best = cv::Rect(left, r - top + 1, c - left, top);
        }
      }
      stack.push_back(c);
    }
  }
  return best;
}

cv::Mat ReadOrthophotoGrey(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw InputError(path + ": texture file not found");
  }
  const cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw InputError(path + ": cannot read the texture image");
  if (image.depth() != CV_8U) {
    throw InputError(path + ": expected an 8-bit image, got OpenCV depth " +
                     std::to_string(image.depth()));
  }
  cv::Mat grey;
  switch (image.channels()) {
    case 1:
      grey = image.clone();
      break;
    case 3:
      cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
      break;
    case 4: {
      cv::Mat alpha;
      cv::extractChannel(image, alpha, 3);
      const cv::Rect valid = LargestValidRectangle(alpha);
      if (valid.width < kPyramidMultiple || valid.height < kPyramidMultiple) {
        throw InputError(path + ": the valid (alpha > 0) area is smaller than 16x16 px");
      }
      cv::cvtColor(image(valid), grey, cv::COLOR_BGRA2GRAY);
      break;
    }
    default:
      throw InputError(path + ": expected 1, 3 or 4 channels, got " +
                       std::to_string(image.channels()));
  }
  if (grey.cols < kPyramidMultiple || grey.rows < kPyramidMultiple) {
    throw InputError(path + ": texture smaller than 16x16 px");
  }
  return grey;
}

cv::Mat ProceduralTexture(int size_px, double m_per_px, std::uint64_t seed) {
  VIGIL_CHECK(size_px >= 16, "procedural texture too small");
  const int n = size_px;
  cv::Mat t(n, n, CV_32F);
  // Soil and vegetation: value noise, octaves from 64 m down to 2 texels.
  ValueNoise2 soil(seed, /*cell=*/64.0 / m_per_px, /*octaves=*/7, /*gain=*/0.6);
  for (int r = 0; r < n; ++r) {
    float* row = t.ptr<float>(r);
    for (int c = 0; c < n; ++c) row[c] = static_cast<float>(110.0 + 45.0 * soil(c, r));
  }
  Rng rng(seed ^ 0x5eed'7e87'0000'0001ULL);
  const double px_per_m = 1.0 / m_per_px;
  auto rotated_box = [&](double cx, double cy, double a_m, double b_m, double angle) {
    const double ca = std::cos(angle);
    const double sa = std::sin(angle);
    std::vector<cv::Point> poly;
    for (const auto& [sx, sy] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
      const double x = 0.5 * sx * a_m * px_per_m;
      const double y = 0.5 * sy * b_m * px_per_m;
      poly.emplace_back(static_cast<int>(std::lround(cx + ca * x - sa * y)),
                        static_cast<int>(std::lround(cy + sa * x + ca * y)));
    }
    return poly;
  };
  // Fields: large patches, shifted in brightness, with their own texture from the noise.
  const int fields = static_cast<int>(std::lround(12.0 * n * n * m_per_px * m_per_px / 1e4));
  for (int i = 0; i < fields; ++i) {
    cv::Mat layer = cv::Mat::zeros(n, n, CV_8U);
    const auto poly = rotated_box(rng.Uniform(0, n), rng.Uniform(0, n), rng.Uniform(20, 70),
                                  rng.Uniform(20, 70), rng.Uniform(0, kPi));
    cv::fillConvexPoly(layer, poly, cv::Scalar(1));
    const float shift = static_cast<float>(rng.Uniform(-50.0, 50.0));
    const float contrast = static_cast<float>(rng.Uniform(0.4, 1.2));
    const cv::Rect box = cv::boundingRect(poly) & cv::Rect(0, 0, n, n);
    for (int r = box.y; r < box.y + box.height; ++r) {
      const unsigned char* inside = layer.ptr<unsigned char>(r);
      float* row = t.ptr<float>(r);
      for (int c = box.x; c < box.x + box.width; ++c) {
        if (inside[c]) row[c] = 110.0f + shift + contrast * (row[c] - 110.0f);
      }
    }
  }
  // Roads: a few straight strips, 5–8 m wide.
  const int roads = std::max(2, static_cast<int>(std::lround(n * m_per_px / 80.0)));
  for (int i = 0; i < roads; ++i) {
    const cv::Point a(static_cast<int>(rng.Uniform(0, n)), 0);
    const cv::Point b(static_cast<int>(rng.Uniform(0, n)), n - 1);
    const bool vertical = i % 2 == 0;
    const int width = static_cast<int>(std::lround(rng.Uniform(5.0, 8.0) * px_per_m));
    const float grey = static_cast<float>(rng.Uniform(140.0, 190.0));
    cv::line(t, vertical ? a : cv::Point(a.y, a.x), vertical ? b : cv::Point(b.y, b.x),
             cv::Scalar(grey), width);
  }
  // Buildings, sheds and yards: small boxes with a dark shadow on one side.
  const int boxes = static_cast<int>(std::lround(40.0 * n * n * m_per_px * m_per_px / 1e4));
  for (int i = 0; i < boxes; ++i) {
    const double cx = rng.Uniform(0, n);
    const double cy = rng.Uniform(0, n);
    const double a = rng.Uniform(5.0, 18.0);
    const double b = rng.Uniform(5.0, 18.0);
    const double angle = rng.Uniform(0, kPi);
    const double shadow = 2.0 * px_per_m;
    cv::fillConvexPoly(t, rotated_box(cx + shadow, cy + shadow, a, b, angle),
                       cv::Scalar(rng.Uniform(20.0, 50.0)));
    cv::fillConvexPoly(t, rotated_box(cx, cy, a, b, angle), cv::Scalar(rng.Uniform(60.0, 240.0)));
  }
  // Fine grain (gravel, grass) at texel scale.
  ValueNoise2 grain(seed ^ 0x9a41'0000'0000'0002ULL, 1.5, 1, 0.5);
  for (int r = 0; r < n; ++r) {
    float* row = t.ptr<float>(r);
    for (int c = 0; c < n; ++c) {
      row[c] = std::clamp(row[c] + 8.0f * static_cast<float>(grain(c, r)), 0.0f, 255.0f);
    }
  }
  return t;
}

bool HasOrthophoto(const std::string& dir) {
  std::error_code ec;
  const std::filesystem::path d(dir);
  return std::filesystem::is_regular_file(d / kPix4dTextureFile, ec) ||
         std::filesystem::is_regular_file(d / kUsgsTextureFile, ec);
}

std::string FindTextureDir(const std::string& dir, const std::string& root) {
  const std::filesystem::path d(dir);
  if (d.is_absolute() || HasOrthophoto(dir) || root.empty()) return dir;
  const std::filesystem::path beside_root = std::filesystem::path(root) / d;
  return HasOrthophoto(beside_root.string()) ? beside_root.lexically_normal().string() : dir;
}

std::shared_ptr<const GroundTexture> LoadGroundTexture(const GroundTextureOptions& options) {
  options.Validate("texture");
  const std::filesystem::path dir(options.texture_dir);
  const std::string pix4d = (dir / kPix4dTextureFile).string();
  const std::string usgs = (dir / kUsgsTextureFile).string();
  TextureSource choice = options.texture;
  if (choice == TextureSource::kAuto) {
    choice = std::filesystem::is_regular_file(pix4d) ? TextureSource::kPix4d
                                                     : TextureSource::kProcedural;
  }
  if (choice == TextureSource::kPix4d) {
    return std::make_shared<GroundTexture>(ReadOrthophotoGrey(pix4d), kPix4dMetresPerPixel,
                                           "pix4d: " + pix4d);
  }
  if (choice == TextureSource::kUsgs) {
    return std::make_shared<GroundTexture>(ReadOrthophotoGrey(usgs), kUsgsMetresPerPixel,
                                           "usgs: " + usgs);
  }
  return std::make_shared<GroundTexture>(
      ProceduralTexture(options.procedural_size_px, options.procedural_m_per_px,
                        options.procedural_seed),
      options.procedural_m_per_px, "procedural: seed " + std::to_string(options.procedural_seed));
}

}  // namespace vigil
