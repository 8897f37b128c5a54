// vigil simulate: writes a simulated flight as an EuRoC/ASL-style dataset folder.
#include <cstdio>

#include "commands.h"
#include "common.h"
#include "vigil/io/euroc.h"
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
  CLI::App* cmd = app.add_subcommand("simulate", "simulate a flight and write it as a dataset folder");
  cmd->add_option("--scenario", args->scenario, "scenario name (see `vigil config --dump-defaults`)");
  cmd->add_option("--seed", args->seed, "simulator seed (default: run.seed)");
  AddConfigOptions(*cmd, args->config);
  cmd->add_option("--out", args->out, "output folder")->required();
  cmd->callback([args] {
    std::vector<std::string> extra;
    if (!args->scenario.empty()) extra.push_back("sim.scenario=" + args->scenario);
    if (args->seed) extra.push_back("run.seed=" + std::to_string(*args->seed));
    const Config config = LoadResolvedConfig(args->config, extra);
    const Dataset data = Simulate(config.sim, config.run.seed, LoadScenarioPoses(config));
    WriteAslDataset(data, args->out);
    std::printf("wrote %s: %zu IMU samples, %zu GPS fixes, %zu truth samples\n", args->out.c_str(),
                data.imu.size(), data.gps.size(), data.truth.size());
  });
}

}  // namespace vigil::cli
