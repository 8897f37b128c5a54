// vigil config: prints the fully resolved configuration (defaults, or defaults + files + sets).
#include <cstdio>

#include "commands.h"
#include "common.h"
#include "vigil/io/config_yaml.h"

namespace vigil::cli {

void RegisterConfig(CLI::App& app) {
  struct Args {
    ConfigArgs config;
    bool dump_defaults = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("config", "print the resolved configuration as YAML");
  cmd->add_flag("--dump-defaults", args->dump_defaults,
                "print the defaults, ignoring --config/--set");
  AddConfigOptions(*cmd, args->config);
  cmd->callback([args] {
    // The configuration as the files and --set make it (data folders are looked up when used).
    const Config config =
        args->dump_defaults ? Config{} : LoadConfig(args->config.files, args->config.sets);
    std::printf("%s", DumpConfig(config).c_str());
  });
}

}  // namespace vigil::cli
