// vigil simulate: writes a simulated flight as an EuRoC/ASL-style dataset folder; with
// images.source = render also its rendered camera images (mav0/cam0).
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "common.h"
#include "vigil/core/error.h"
#include "vigil/io/euroc.h"
#include "vigil/render/flight.h"
#include "vigil/render/renderer.h"
#include "vigil/sim/simulator.h"

namespace vigil::cli {

void RegisterSimulate(CLI::App& app) {
  struct Args {
    ConfigArgs config;
    std::string scenario;
    std::optional<std::uint64_t> seed;
    std::string out;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd =
      app.add_subcommand("simulate", "simulate a flight and write it as a dataset folder");
  cmd->add_option("--scenario", args->scenario,
                  "scenario name (see `vigil config --dump-defaults`)");
  cmd->add_option("--seed", args->seed, "simulator seed (default: run.seed)");
  AddConfigOptions(*cmd, args->config);
  cmd->add_option("--out", args->out, "output folder")->required();
  cmd->callback([args] {
    const Config config = LoadScenarioConfig(args->config, args->scenario, args->seed);
    if (config.images.source == ImageSource::kFolder) {
      throw InputError(
          "images.source: simulate renders images (render) or writes none (none); "
          "folder is for `vigil run --dataset`");
    }
    SimOptions sim = config.sim;
    const bool render = config.images.source == ImageSource::kRender;
    if (render) sim.camera_sim.enabled = false;  // the images replace the landmark frames
    const std::optional<GeodeticGpsLog> recorded_gps = LoadScenarioGps(config);
    const Dataset data = Simulate(sim, config.run.seed, LoadScenarioPoses(config),
                                  recorded_gps ? &*recorded_gps : nullptr);
    for (const std::string& w : data.warnings) {
      std::fprintf(stderr, "vigil: warning: %s\n", w.c_str());
    }
    WriteAslDataset(data, args->out);
    std::printf("wrote %s: %zu IMU samples, %zu GPS fixes, %zu truth samples, %zu camera frames\n",
                args->out.c_str(), data.imu.size(), data.gps.size(), data.truth.size(),
                data.frames.size());
    if (render) {
      // Rendered one at a time into mav0/cam0 (data.csv, data/*.png, sensor.yaml); run them with
      // `vigil run --dataset <out> --set images.source=folder`.
      const GroundRenderer renderer(config.images.render, Camera(sim.camera_sim.camera));
      const std::string cam_dir = (std::filesystem::path(args->out) / "mav0" / "cam0").string();
      const std::size_t n =
          RenderFlightToFolder(renderer, data.truth, sim.camera_sim.rate_hz, cam_dir);
      std::printf("rendered %zu images into %s\n", n, cam_dir.c_str());
    }
  });
}

}  // namespace vigil::cli
