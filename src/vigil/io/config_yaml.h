// Strict YAML loading and dumping of vigil::Config (style.md §4). Generic visitors walk each
// options struct's Visit(): an unknown key, a mistyped value or unparsable YAML throws InputError
// naming the file, the line and the dotted key; a missing key keeps its default. DumpConfig writes
// the fully resolved configuration, with each field's doc as a comment, and reads back identically.
#pragma once

#include <string>
#include <vector>

#include "vigil/pipeline/config.h"

namespace vigil {

/// Defaults, then each YAML file in order, then each `--set` assignment
/// ("estimator.initial.p_m=0.2", "sim.imu.initial_beta_a=[0,0,0]"; the value is read as a YAML
/// scalar or flow sequence), then Config::Validate(). Errors name "<file>:<line>" (or "--set
/// '<assignment>'") and the key.
Config LoadConfig(const std::vector<std::string>& yaml_files, const std::vector<std::string>& sets);

/// The whole configuration as YAML with doc comments; doubles in shortest round-trip form, so
/// LoadConfig reads it back to an identical Config.
std::string DumpConfig(const Config& config);

}  // namespace vigil
