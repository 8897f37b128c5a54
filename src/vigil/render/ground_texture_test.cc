#include "vigil/render/ground_texture.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vigil/core/random.h"
#include "vigil/render/render_test_util.h"

namespace vigil {
namespace {

using render_test::Contains;
using render_test::Exists;
using render_test::MessageOf;
using render_test::SharedData;

// Uniform random grey levels: a texture with structure at every texel.
cv::Mat RandomGrey(int rows, int cols, std::uint64_t seed) {
  Rng rng(seed);
  cv::Mat t(rows, cols, CV_32F);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) t.at<float>(r, c) = static_cast<float>(rng.Uniform(0.0, 255.0));
  }
  return t;
}

TEST(GroundTexture, SamplesTexelCentresExactlyAndInterpolatesBilinearly) {
  const cv::Mat grey = RandomGrey(32, 48, 11);
  const double m = 0.5;
  const GroundTexture tex(grey, m, "random");
  ASSERT_EQ(tex.width(), 48);
  ASSERT_EQ(tex.height(), 32);
  auto x_of_row = [&](double r) { return -(r - 0.5 * (tex.height() - 1)) * m; };
  auto y_of_col = [&](double c) { return (c - 0.5 * (tex.width() - 1)) * m; };
  for (const auto& [r, c] : {std::pair{0, 0}, {5, 7}, {31, 47}, {16, 20}}) {
    EXPECT_NEAR(tex.texel(x_of_row(r), y_of_col(c)), grey.at<float>(r, c), 1e-3);
  }
  const float mid = 0.25f * (grey.at<float>(5, 7) + grey.at<float>(5, 8) + grey.at<float>(6, 7) +
                             grey.at<float>(6, 8));
  EXPECT_NEAR(tex.texel(x_of_row(5.5), y_of_col(7.5)), mid, 1e-3);
}

TEST(GroundTexture, MirrorTilingIsContinuousAndMirroredAcrossTileEdges) {
  const GroundTexture tex(RandomGrey(64, 80, 12), 0.35, "random");
  const double m = tex.m_per_px();
  const double east_edge = 0.5 * tex.width() * m;     // between texel W-1 and its mirror image
  const double south_edge = -0.5 * tex.height() * m;  // between row H-1 and its mirror image
  for (const double footprint : {0.0, 2.0 * m, 5.0 * m, 12.0 * m}) {
    for (const double x : {-3.1, 0.0, 7.77}) {
      // Continuity: the value just across the edge equals the value just before it.
      EXPECT_NEAR(tex.Sample(x, east_edge - 1e-4, footprint),
                  tex.Sample(x, east_edge + 1e-4, footprint), 0.05)
          << "footprint " << footprint;
      // Mirror symmetry about the edge, and the period of two tiles.
      for (const double a : {0.1, 0.37, 1.9, 6.0}) {
        EXPECT_NEAR(tex.Sample(x, east_edge - a, footprint),
                    tex.Sample(x, east_edge + a, footprint), 1e-3);
        EXPECT_NEAR(tex.Sample(south_edge - a, x, footprint),
                    tex.Sample(south_edge + a, x, footprint), 1e-3);
      }
      EXPECT_NEAR(tex.Sample(x, 1.3, footprint),
                  tex.Sample(x, 1.3 + 2.0 * tex.width() * m, footprint), 1e-2);
      EXPECT_NEAR(tex.Sample(1.3, x, footprint),
                  tex.Sample(1.3 - 6.0 * tex.height() * m, x, footprint), 1e-2);
    }
  }
}

TEST(GroundTexture, LargeFootprintAveragesTexelScaleDetailAway) {
  // One-texel checkerboard: point samples alternate 0 / 255, a footprint of 4 texels sees grey.
  cv::Mat board(64, 64, CV_32F);
  for (int r = 0; r < 64; ++r) {
    for (int c = 0; c < 64; ++c) board.at<float>(r, c) = ((r + c) % 2) ? 255.0f : 0.0f;
  }
  const GroundTexture tex(board, 1.0, "checkerboard");
  ASSERT_GE(tex.levels(), 3);
  double max_dev_point = 0.0;
  double max_dev_filtered = 0.0;
  for (int k = 0; k < 50; ++k) {
    const double x = -20.0 + 0.37 * k;  // on texel centres (±0.5 + integer)
    const double y = 0.5 + std::round(0.8 * k);
    max_dev_point =
        std::max(max_dev_point, std::abs(tex.Sample(std::round(x) + 0.5, y, 0.0) - 127.5));
    max_dev_filtered = std::max(max_dev_filtered, std::abs(tex.Sample(x, y + 0.3, 4.0) - 127.5));
  }
  EXPECT_NEAR(max_dev_point, 127.5, 1e-3);
  EXPECT_LT(max_dev_filtered, 1.0);
}

TEST(GroundTexture, LargestValidRectangleFindsTheInterior) {
  cv::Mat mask = cv::Mat::zeros(40, 50, CV_8U);
  // A tilted valid quadrilateral (like an orthophoto's no-data border) plus a stray valid pixel.
  const std::vector<cv::Point> quad = {{10, 2}, {47, 8}, {40, 37}, {3, 30}};
  cv::fillConvexPoly(mask, quad, cv::Scalar(255));
  mask.at<unsigned char>(0, 0) = 255;
  const cv::Rect r = LargestValidRectangle(mask);
  ASSERT_GT(r.area(), 0);
  EXPECT_EQ(cv::countNonZero(mask(r)), r.area()) << "rectangle contains invalid pixels";
  // No row or column next to it can be added without including an invalid pixel.
  for (const cv::Rect& grown :
       {cv::Rect(r.x - 1, r.y, r.width + 1, r.height),
        cv::Rect(r.x, r.y - 1, r.width, r.height + 1), cv::Rect(r.x, r.y, r.width + 1, r.height),
        cv::Rect(r.x, r.y, r.width, r.height + 1)}) {
    const cv::Rect inside = grown & cv::Rect(0, 0, mask.cols, mask.rows);
    if (inside == grown) {
      EXPECT_LT(cv::countNonZero(mask(grown)), grown.area());
    }
  }
  // Brute force check of optimality on this small mask.
  int best = 0;
  for (int y0 = 0; y0 < mask.rows; ++y0) {
    for (int x0 = 0; x0 < mask.cols; ++x0) {
      for (int y1 = y0 + 1; y1 <= mask.rows; ++y1) {
        for (int x1 = x0 + 1; x1 <= mask.cols; ++x1) {
          const cv::Rect c(x0, y0, x1 - x0, y1 - y0);
          if (c.area() > best && cv::countNonZero(mask(c)) == c.area()) best = c.area();
        }
      }
    }
  }
  EXPECT_EQ(r.area(), best);
}

TEST(GroundTexture, ReadsThePix4dOrthophotoWithoutItsNoDataBorder) {
  const std::string path = SharedData(std::string("textures/") + kPix4dTextureFile);
  if (!Exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const cv::Mat rgba = cv::imread(path, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(rgba.channels(), 4);
  cv::Mat alpha;
  cv::extractChannel(rgba, alpha, 3);
  const cv::Rect valid = LargestValidRectangle(alpha);
  EXPECT_EQ(cv::countNonZero(alpha(valid)), valid.area());
  EXPECT_GT(valid.area(), rgba.rows * rgba.cols / 3) << valid;
  const cv::Mat grey = ReadOrthophotoGrey(path);
  EXPECT_EQ(grey.size(), valid.size());
  EXPECT_EQ(grey.type(), CV_8UC1);
  // No black no-data pixels (RGBA 0, 0, 0, 0) left.
  EXPECT_EQ(cv::countNonZero(grey), grey.rows * grey.cols);
  const auto tex =
      LoadGroundTexture(GroundTextureOptions{TextureSource::kPix4d, SharedData("textures")});
  EXPECT_DOUBLE_EQ(tex->m_per_px(), 0.35);
  EXPECT_TRUE(Contains(tex->source(), "pix4d"));
}

TEST(GroundTexture, ReadsTheUsgsOrthophoto) {
  const std::string path = SharedData(std::string("textures/") + kUsgsTextureFile);
  if (!Exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const cv::Mat grey = ReadOrthophotoGrey(path);
  EXPECT_EQ(grey.cols, 383);
  EXPECT_EQ(grey.rows, 232);
  GroundTextureOptions o;
  o.texture = TextureSource::kUsgs;
  o.texture_dir = SharedData("textures");
  const auto tex = LoadGroundTexture(o);
  EXPECT_DOUBLE_EQ(tex->m_per_px(), 0.15);
  EXPECT_EQ(tex->width(), 368);  // cropped to a multiple of 16
  EXPECT_EQ(tex->height(), 224);
}

TEST(GroundTexture, AutoFallsBackToProceduralWithoutTheData) {
  GroundTextureOptions o;
  o.texture_dir = "/nonexistent/vigil/textures";
  const auto tex = LoadGroundTexture(o);
  EXPECT_TRUE(Contains(tex->source(), "procedural")) << tex->source();
  EXPECT_EQ(tex->width(), o.procedural_size_px);
  double lo = 1e9, hi = -1e9;
  for (int k = 0; k < 1000; ++k) {
    const float v = tex->texel(0.17 * k - 80.0, 0.11 * k * k - 50.0);
    lo = std::min<double>(lo, v);
    hi = std::max<double>(hi, v);
  }
  EXPECT_GT(hi - lo, 100.0) << "procedural texture has too little contrast";
}

TEST(GroundTexture, ARelativeFolderIsFoundBesideTheRootWhenNotHere) {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / "vigil_texture_root";
  const std::string rel = "vigil_texture_rel_8f3a/textures";  // not below the working directory
  fs::remove_all(root);
  fs::create_directories(root / rel);
  EXPECT_FALSE(HasOrthophoto((root / rel).string()));
  EXPECT_EQ(FindTextureDir(rel, root.string()), rel) << "no orthophoto beside the root either";
  std::ofstream(root / rel / kPix4dTextureFile) << "";
  EXPECT_TRUE(HasOrthophoto((root / rel).string()));
  EXPECT_EQ(FindTextureDir(rel, root.string()), (root / rel).lexically_normal().string());
  EXPECT_EQ(FindTextureDir(rel, ""), rel) << "no root: as given";
  const std::string absolute = (root / "elsewhere").string();
  EXPECT_EQ(FindTextureDir(absolute, root.string()), absolute) << "absolute: as given";
  fs::remove_all(root);
}

TEST(GroundTexture, NamedRealTextureThatIsMissingThrowsNamingTheFile) {
  for (const TextureSource which : {TextureSource::kPix4d, TextureSource::kUsgs}) {
    GroundTextureOptions o;
    o.texture = which;
    o.texture_dir = "/nonexistent/vigil/textures";
    const std::string message = MessageOf([&] { LoadGroundTexture(o); });
    EXPECT_TRUE(Contains(message, "/nonexistent/vigil/textures/")) << message;
    EXPECT_TRUE(Contains(message, std::string(ToString(which)))) << message;
  }
}

TEST(GroundTexture, OptionsValidationNamesTheField) {
  GroundTextureOptions o;
  o = {};
  o.procedural_size_px = 1000;
  EXPECT_TRUE(Contains(MessageOf([&] { o.Validate("t"); }), "t.procedural_size_px"));
  o = {};
  o.procedural_m_per_px = 0.0;
  EXPECT_TRUE(Contains(MessageOf([&] { o.Validate("t"); }), "t.procedural_m_per_px"));
}

TEST(GroundTexture, ProceduralIsDeterministicForASeedAndHasCorners) {
  const cv::Mat a = ProceduralTexture(512, 0.25, 7);
  const cv::Mat b = ProceduralTexture(512, 0.25, 7);
  const cv::Mat c = ProceduralTexture(512, 0.25, 8);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1) / a.total(), 5.0);
  // Shi-Tomasi corners at the rendered ground sample distance (0.375 m ~ 1.5 texels).
  cv::Mat grey8;
  a.convertTo(grey8, CV_8U);
  cv::Mat small;
  cv::resize(grey8, small, cv::Size(), 1.0 / 1.5, 1.0 / 1.5, cv::INTER_AREA);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(small, corners, 500, 0.01, 10.0);
  EXPECT_GE(corners.size(), 150u);
}

}  // namespace
}  // namespace vigil
