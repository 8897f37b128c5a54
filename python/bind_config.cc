// vigil.Config (pipeline/config.h loaded by io/config_yaml.h) and the scenario presets
// (pipeline/scenario_presets.h). A Python Config is the CLI's recipe: YAML files, then `key=value`
// assignments, resolved and validated by LoadConfig, so that Python and `vigil run --set` accept
// and refuse exactly the same values. Values are read back through Config::Visit, typed.
#include <cmath>
#include <string>
#include <vector>

#include "bindings.h"
#include "vigil/core/enum_names.h"
#include "vigil/core/error.h"
#include "vigil/io/config_yaml.h"
#include "vigil/pipeline/scenario_presets.h"
#include "vigil/sim/simulator.h"

namespace vigil::python {

PyConfig::PyConfig(std::vector<std::string> files, std::vector<std::string> sets)
    : files_(std::move(files)), sets_(std::move(sets)), config_(LoadConfig(files_, sets_)) {}

void PyConfig::Set(const std::vector<std::string>& assignments) {
  std::vector<std::string> sets = sets_;
  sets.insert(sets.end(), assignments.begin(), assignments.end());
  config_ = LoadConfig(files_, sets);  // throws before anything changes
  sets_ = std::move(sets);
}

namespace {

/// Config::Visit into nested Python dicts, each value with its own Python type (enums as their
/// config word, vectors as [x, y, z]).
class ToPython {
 public:
  explicit ToPython(py::dict& out) : out_(out) {}

  template <class T>
  void operator()(const char* name, T& field, const char* /*doc*/) {
    if constexpr (requires(T & t, ToPython & v) { t.Visit(v); }) {
      py::dict inner;
      ToPython visitor(inner);
      field.Visit(visitor);
      out_[name] = inner;
    } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
      out_[name] = ToList(field);
    } else if constexpr (NamedEnum<T>) {
      out_[name] = py::str(std::string(ToString(field)));
    } else {
      out_[name] = py::cast(field);
    }
  }

 private:
  py::dict& out_;
};

py::dict ConfigDict(const Config& config) {
  Config copy = config;  // Visit takes a mutable config
  py::dict out;
  ToPython visitor(out);
  copy.Visit(visitor);
  return out;
}

/// The value at a dotted key ("estimator.initial.p_m", or a section such as "run").
py::object GetKey(const Config& config, const std::string& key) {
  py::object node = ConfigDict(config);
  std::string path;
  std::size_t begin = 0;
  while (true) {
    const std::size_t dot = key.find('.', begin);
    const std::string part = key.substr(begin, dot == std::string::npos ? dot : dot - begin);
    if (!py::isinstance<py::dict>(node) || !node.cast<py::dict>().contains(part)) {
      std::string known;
      if (py::isinstance<py::dict>(node)) {
        for (const auto& kv : node.cast<py::dict>()) {
          known += (known.empty() ? "" : ", ") + kv.first.cast<std::string>();
        }
      }
      throw py::key_error("config has no key '" + key + "'" +
                          (known.empty()
                               ? std::string()
                               : " (known keys under '" + (path.empty() ? "the top level" : path) +
                                     "': " + known + ")"));
    }
    node = node.cast<py::dict>()[py::str(part)];
    path += (path.empty() ? "" : ".") + part;
    if (dot == std::string::npos) return node;
    begin = dot + 1;
  }
}

/// A Python value as the YAML text after `--set key=`: bool true/false, numbers in shortest
/// round-trip form (NaN .nan, infinities .inf), sequences as flow sequences, and anything else
/// (a str in particular) as its own text, read by the same strict reader as on the command line.
std::string YamlValue(const py::handle& value) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::float_>(value)) {
    const double x = value.cast<double>();
    if (std::isnan(x)) return ".nan";
    if (std::isinf(x)) return x > 0 ? ".inf" : "-.inf";
    return py::repr(value).cast<std::string>();  // Python's repr is the shortest round trip
  }
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::isinstance<py::sequence>(value)) {
    std::string out = "[";
    for (const py::handle item : value) {
      if (out.size() > 1) out += ", ";
      out += YamlValue(item);
    }
    return out + "]";
  }
  return py::str(value).cast<std::string>();
}

std::vector<std::string> Assignments(const py::dict& values) {
  std::vector<std::string> out;
  for (const auto& kv : values) {
    out.push_back(kv.first.cast<std::string>() + "=" + YamlValue(kv.second));
  }
  return out;
}

std::vector<std::string> OrEmpty(const std::optional<std::vector<std::string>>& v) {
  return v ? *v : std::vector<std::string>{};
}

/// The configuration of `vigil run --scenario NAME [--seed N]` (tools/vigil/common.cc
/// LoadScenarioConfig): a preset's assignments after the files and before the user's, then
/// sim.scenario and run.seed, which win.
PyConfig ForScenario(const std::string& name, const std::optional<std::uint64_t>& seed,
                     const std::vector<std::string>& files, const std::vector<std::string>& sets) {
  std::vector<std::string> all;
  const ScenarioPreset* preset = FindScenarioPreset(name);
  if (preset) {
    all = preset->sets;
    all.insert(all.end(), sets.begin(), sets.end());
    all.push_back("sim.scenario=" + preset->base_scenario);
  } else {
    all = sets;
    all.push_back("sim.scenario=" + name);
  }
  if (seed) all.push_back("run.seed=" + std::to_string(*seed));
  PyConfig config(files, all);
  if (preset) config.set_preset(preset->name);
  return config;
}

}  // namespace

void BindConfig(py::module_& m) {
  py::class_<PyConfig>(m, "Config", R"doc(
The whole run configuration (simulator, estimator, navigator, run, integrity, images, dataset,
map), built as the CLI builds it: the defaults, then each YAML file in `files`, then each
"key=value" assignment in `sets` (dotted keys, e.g. "estimator.initial.p_m=0.2"; the value is
YAML: a scalar or a flow sequence "[0, 0, 9.81]"), validated. Later assignments win. An unknown
key, a mistyped value or an invalid combination raises vigil.InputError naming the file:line or
the assignment and the key; the config is then left as it was.

    cfg = vigil.Config(sets=["run.duration_s=30"])
    cfg.set("estimator.initial.p_m=0.2")
    cfg["run.seed"] = 7
    print(cfg["estimator.initial"], cfg.dump())
)doc")
      .def(py::init([](const std::optional<std::vector<std::string>>& files,
                       const std::optional<std::vector<std::string>>& sets) {
             return PyConfig(OrEmpty(files), OrEmpty(sets));
           }),
           py::arg("files") = py::none(), py::arg("sets") = py::none(),
           "Defaults, then the YAML `files` in order, then the `sets` assignments in order.")
      .def_static(
          "for_scenario",
          [](const std::string& name, const std::optional<std::uint64_t>& seed,
             const std::optional<std::vector<std::string>>& files,
             const std::optional<std::vector<std::string>>& sets) {
            return ForScenario(name, seed, OrEmpty(files), OrEmpty(sets));
          },
          py::arg("name"), py::arg("seed") = py::none(), py::arg("files") = py::none(),
          py::arg("sets") = py::none(),
          R"doc(The configuration of `vigil run --scenario NAME [--seed N]`: `name` is a simulator
scenario (scenario_names()) or a preset (scenario_presets(): its assignments come after the files
and before `sets`, its base scenario becomes sim.scenario); `seed` sets run.seed last.)doc")
      .def(
          "set",
          [](PyConfig& self, const py::args& assignments) {
            self.Set(assignments.cast<std::vector<std::string>>());
          },
          R"doc(Applies "key=value" assignments (one or more strings) after the existing ones, as
`--set` does, all at once: the config must be valid after the last, not after each.)doc")
      .def(
          "update", [](PyConfig& self, const py::dict& values) { self.Set(Assignments(values)); },
          py::arg("values"),
          R"doc(Applies {dotted key: value} at once. Python values become YAML text: bool
true/false, numbers in shortest round-trip form (nan .nan), lists/tuples flow sequences, a str as
it is (as after `--set key=`, so enum words and paths are given plainly).)doc")
      .def(
          "get",
          [](const PyConfig& self, const std::string& key) { return GetKey(self.config(), key); },
          py::arg("key"),
          R"doc(The resolved value at a dotted key (a float, int, bool, str, [x, y, z], or a dict
for a section such as "estimator.initial"); KeyError for an unknown key, naming the known ones.)doc")
      .def(
          "__getitem__",
          [](const PyConfig& self, const std::string& key) { return GetKey(self.config(), key); },
          "cfg[key]: the same as cfg.get(key).")
      .def(
          "__setitem__",
          [](PyConfig& self, const std::string& key, const py::object& value) {
            py::dict d;
            d[py::str(key)] = value;
            self.Set(Assignments(d));
          },
          "cfg[key] = value: the same as cfg.update({key: value}).")
      .def(
          "to_dict", [](const PyConfig& self) { return ConfigDict(self.config()); },
          "The whole resolved configuration as nested dicts (the layout of dump()).")
      .def(
          "dump", [](const PyConfig& self) { return DumpConfig(self.config()); },
          R"doc(The resolved configuration as YAML with each field's doc as a comment (what
`vigil config --dump-defaults` prints and a run writes as resolved_config.yaml); a file with this
text loads back to an identical Config.)doc")
      .def_property(
          "seed", [](const PyConfig& self) { return self.config().run.seed; },
          [](PyConfig& self, std::uint64_t seed) {
            self.Set({"run.seed=" + std::to_string(seed)});
          },
          "run.seed: the simulator seed of run_scenario and simulate.")
      .def_property(
          "scenario", [](const PyConfig& self) { return self.config().sim.scenario; },
          [](PyConfig& self, const std::string& s) { self.Set({"sim.scenario=" + s}); },
          "sim.scenario: the simulator's flight (scenario_names()); presets: Config.for_scenario.")
      .def_property(
          "duration_s", [](const PyConfig& self) { return self.config().run.duration_s; },
          [](PyConfig& self, double s) {
            py::dict d;
            d["run.duration_s"] = s;
            self.Set(Assignments(d));
          },
          "run.duration_s: stop the run this long after its start, s; 0 = the whole data.")
      .def_property_readonly(
          "preset",
          [](const PyConfig& self) -> py::object {
            if (self.preset().empty()) return py::none();
            return py::str(self.preset());
          },
          "The scenario preset of Config.for_scenario (None if none): runs are named after it.")
      .def_property_readonly(
          "files", [](const PyConfig& self) { return self.files(); },
          "The YAML files of the recipe, in order.")
      .def_property_readonly(
          "sets", [](const PyConfig& self) { return self.sets(); },
          "The assignments of the recipe, in order (a preset's included).")
      .def(
          "copy", [](const PyConfig& self) { return PyConfig(self); },
          "An independent copy (same recipe).")
      .def("__copy__", [](const PyConfig& self) { return PyConfig(self); })
      .def("__deepcopy__", [](const PyConfig& self, const py::dict&) { return PyConfig(self); })
      .def("__repr__", [](const PyConfig& self) {
        return "vigil.Config(files=" + py::repr(py::cast(self.files())).cast<std::string>() +
               ", sets=" + py::repr(py::cast(self.sets())).cast<std::string>() + ")";
      });

  m.def("scenario_names", &ScenarioNames,
        "The simulator's scenarios (sim.scenario): straight_level, zigzag_level, ... and "
        "from_file.");
  m.def(
      "scenario_presets",
      [] {
        py::list out;
        for (const ScenarioPreset& p : ScenarioPresets()) {
          py::dict d;
          d["name"] = p.name;
          d["base_scenario"] = p.base_scenario;
          d["sets"] = p.sets;
          d["description"] = p.description;
          out.append(d);
        }
        return out;
      },
      "The named presets Config.for_scenario accepts besides the simulator's scenarios: a list of "
      "{name, base_scenario, sets, description}.");
}

}  // namespace vigil::python
