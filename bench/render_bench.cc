// Rendering speed of the synthetic camera (scenarios.md §1 camera: 640×480, f = 400 px, nadir,
// 150 m above ground): frames per second of the flat textured ground (Pix4D orthophoto when the
// shared data is present, else the procedural texture), of the city world and of the relief
// variant, one core. A 120 s flight at 20 Hz is 2400 frames.
#include <Eigen/Geometry>
#include <benchmark/benchmark.h>
#include <cmath>
#include <filesystem>

#include "vigil/core/units.h"
#include "vigil/render/renderer.h"
#include "vigil/vision_options/render_options.h"

namespace {

std::string TextureDir() {
#ifdef VIGIL_SHARED_DATA_DIR
  return std::string(VIGIL_SHARED_DATA_DIR) + "/textures";
#else
  return "../shared/data/textures";
#endif
}

void RunFrames(benchmark::State& state, const vigil::RenderOptions& options) {
  const vigil::Camera camera{vigil::CameraOptions{}};
  const vigil::GroundRenderer renderer(options, camera);
  // North-west heading, straight and level at 150 m, 25 m/s: a new pose every frame (20 Hz).
  const double heading = -0.25 * vigil::kPi;
  const Eigen::Matrix3d R_NB =
      Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
      Eigen::AngleAxisd(2.0 * vigil::kDegToRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d R_BN = R_NB.transpose();
  int k = 0;
  for (auto _ : state) {
    const double s = 1.25 * k++;
    const Eigen::Vector3d p_NB(s * std::cos(heading), s * std::sin(heading), -150.0);
    cv::Mat image = renderer.Render(R_BN, p_NB);
    benchmark::DoNotOptimize(image.data);
  }
  state.SetItemsProcessed(state.iterations());  // items/s = frames per second
  state.SetLabel(renderer.texture().source());
}

void BM_RenderFlatGround(benchmark::State& state) {
  vigil::RenderOptions o;
  o.texture.texture_dir = TextureDir();  // auto: Pix4D when present
  RunFrames(state, o);
}
BENCHMARK(BM_RenderFlatGround)->Unit(benchmark::kMillisecond);

void BM_RenderFlatGroundProcedural(benchmark::State& state) {
  vigil::RenderOptions o;
  o.texture.texture = vigil::TextureSource::kProcedural;
  RunFrames(state, o);
}
BENCHMARK(BM_RenderFlatGroundProcedural)->Unit(benchmark::kMillisecond);

void BM_RenderCity(benchmark::State& state) {
  vigil::RenderOptions o;
  o.texture.texture_dir = TextureDir();
  o.world = vigil::RenderWorld::kCity;
  RunFrames(state, o);
}
BENCHMARK(BM_RenderCity)->Unit(benchmark::kMillisecond);

void BM_RenderTerrain(benchmark::State& state) {
  vigil::RenderOptions o;
  o.texture.texture_dir = TextureDir();
  o.terrain.relief_m = 10.0;
  RunFrames(state, o);
}
BENCHMARK(BM_RenderTerrain)->Unit(benchmark::kMillisecond);

void BM_RenderSensorNoiseBlur(benchmark::State& state) {
  vigil::RenderOptions o;
  o.texture.texture_dir = TextureDir();
  o.sensor_noise_sigma = 2.0;
  o.motion_blur = true;
  o.motion_blur_samples = 3;
  const vigil::GroundRenderer renderer(o, vigil::Camera{vigil::CameraOptions{}});
  std::vector<vigil::BodyPose> poses(3);
  for (int i = 0; i < 3; ++i) {
    poses[static_cast<std::size_t>(i)].p_NB = Eigen::Vector3d(0.06 * i, 0, -150);
  }
  vigil::TimeNs t = 0;
  for (auto _ : state) {
    cv::Mat image = renderer.RenderSensor(t += 50'000'000, poses);
    benchmark::DoNotOptimize(image.data);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderSensorNoiseBlur)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
