#include "vigil/io/config_yaml.h"

#include <gtest/gtest.h>

#include <fmt/format.h>
#include <map>

#include "vigil/core/enum_names.h"
#include "vigil/io/io_test_util.h"

namespace vigil {
namespace {

using io_test::Contains;
using io_test::FreshDir;
using io_test::MessageOf;
using io_test::WriteFile;

/// Every field of a Config as "path" -> exact text (doubles as hex floats), independent of
/// DumpConfig, so that equality means bit-identical values.
class Flatten {
 public:
  Flatten(std::map<std::string, std::string>& out, std::string prefix)
      : out_(out), prefix_(std::move(prefix)) {}
  template <class T>
  void operator()(const char* name, T& field, const char* /*doc*/) {
    const std::string path = prefix_.empty() ? name : prefix_ + "." + name;
    if constexpr (requires(T & t, Flatten & f) { t.Visit(f); }) {
      Flatten inner(out_, path);
      field.Visit(inner);
    } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
      out_[path] = fmt::format("{:a} {:a} {:a}", field[0], field[1], field[2]);
    } else if constexpr (std::is_same_v<T, double>) {
      out_[path] = fmt::format("{:a}", field);
    } else if constexpr (std::is_enum_v<T>) {
      out_[path] = std::string(ToString(field));
    } else {
      out_[path] = fmt::format("{}", field);
    }
  }

 private:
  std::map<std::string, std::string>& out_;
  std::string prefix_;
};

std::map<std::string, std::string> Fields(Config c) {
  std::map<std::string, std::string> out;
  Flatten f(out, "");
  c.Visit(f);
  return out;
}

Config ReloadDump(const Config& c, const std::string& dir_name) {
  const std::string path = WriteFile(FreshDir(dir_name) + "/dump.yaml", DumpConfig(c));
  return LoadConfig({path}, {});
}

TEST(ConfigYaml, DumpOfDefaultsReadsBackIdentical) {
  const Config defaults;
  const std::map<std::string, std::string> expected = Fields(defaults);
  EXPECT_GT(expected.size(), 40u);
  EXPECT_EQ(Fields(ReloadDump(defaults, "cfg_defaults")), expected);
}

TEST(ConfigYaml, DumpOfModifiedConfigReadsBackIdentical) {
  Config c;
  c.sim.scenario = "from_file";
  c.sim.trajectory.file = "/data/a \"quoted\" path\\with: colon # and hash";
  c.sim.trajectory.speed_mps = 0.1 + 0.2;  // not a short decimal
  c.sim.trajectory.alpha_deg = 1.0 / 3.0;
  c.sim.imu.initial_beta_a = Eigen::Vector3d(1e-300, -2.5e-7, 123456789.123456789);
  c.sim.gps.report_velocity = true;
  c.estimator.initial.p_m = 5e-324 * 1e10;
  c.estimator.max_clones = 37;
  c.estimator.gps.enabled = false;
  c.run.seed = 18446744073709551615ULL;
  const std::map<std::string, std::string> expected = Fields(c);
  EXPECT_NE(expected, Fields(Config{}));
  EXPECT_EQ(Fields(ReloadDump(c, "cfg_modified")), expected);
}

TEST(ConfigYaml, DumpCarriesDocComments) {
  const std::string dump = DumpConfig(Config{});
  EXPECT_TRUE(Contains(dump, "estimator:  # navigation filter\n")) << dump;
  EXPECT_TRUE(Contains(dump, "    p_m: 0.1  # initial position σ per axis, m\n")) << dump;
  EXPECT_TRUE(Contains(dump, "  scenario: \"straight_level\"  #")) << dump;
  EXPECT_TRUE(Contains(dump, "  g_N: [0, 0, 9.81]  # gravity in the world frame, m/s²")) << dump;
}

TEST(ConfigYaml, FilesOverlayInOrderThenSetsAndMissingKeysKeepDefaults) {
  const std::string dir = FreshDir("cfg_overlay");
  const std::string a =
      WriteFile(dir + "/a.yaml", "estimator:\n  initial:\n    p_m: 0.2\n    v_mps: 0.7\n");
  const std::string b = WriteFile(dir + "/b.yaml", "estimator:\n  initial:\n    p_m: 0.3\n");
  const Config c = LoadConfig({a, b}, {"estimator.initial.v_mps=0.4", "sim.scenario=zigzag_level",
                                       "sim.imu.initial_beta_a=[0,0.5,-1e-3]", "run.seed=42",
                                       "estimator.gps.enabled=false"});
  EXPECT_EQ(c.estimator.initial.p_m, 0.3);
  EXPECT_EQ(c.estimator.initial.v_mps, 0.4);
  EXPECT_EQ(c.sim.scenario, "zigzag_level");
  EXPECT_EQ(c.sim.imu.initial_beta_a, Eigen::Vector3d(0.0, 0.5, -1e-3));
  EXPECT_EQ(c.run.seed, 42u);
  EXPECT_FALSE(c.estimator.gps.enabled);
  const Config defaults;
  EXPECT_EQ(c.estimator.initial.theta_deg, defaults.estimator.initial.theta_deg);
  EXPECT_EQ(c.sim.trajectory.speed_mps, defaults.sim.trajectory.speed_mps);
}

TEST(ConfigYaml, EmptyFileKeepsDefaults) {
  const std::string path = WriteFile(FreshDir("cfg_empty") + "/empty.yaml", "# nothing\n");
  EXPECT_EQ(Fields(LoadConfig({path}, {})), Fields(Config{}));
}

TEST(ConfigYaml, UnknownTopLevelKeyNamesFileLineAndKnownKeys) {
  const std::string path =
      WriteFile(FreshDir("cfg_unknown_top") + "/c.yaml", "run:\n  seed: 3\nfoo: 1\n");
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ":3: unknown key 'foo'")) << msg;
  EXPECT_TRUE(Contains(msg, "known keys at this level: sim, estimator, navigator, run")) << msg;
}

TEST(ConfigYaml, UnknownNestedKeyNamesFileLineAndDottedPath) {
  const std::string path = WriteFile(FreshDir("cfg_unknown_nested") + "/c.yaml",
                                     "estimator:\n  initial:\n    p_m: 1\n    p_x: 2\n");
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ":4: unknown key 'estimator.initial.p_x'")) << msg;
  EXPECT_TRUE(Contains(msg, "p_m, theta_deg, v_mps")) << msg;
}

TEST(ConfigYaml, UnknownKeyInSetNamesTheSet) {
  const std::string msg = MessageOf([] { LoadConfig({}, {"estimator.foo=1"}); });
  EXPECT_TRUE(Contains(msg, "--set 'estimator.foo=1': unknown key 'estimator.foo'")) << msg;
}

TEST(ConfigYaml, MistypedDoubleNamesKeyAndLine) {
  const std::string path = WriteFile(FreshDir("cfg_bad_double") + "/c.yaml",
                                     "sim:\n  trajectory:\n    speed_mps: abc\n");
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ":3: sim.trajectory.speed_mps: expected a number, got 'abc'"))
      << msg;
}

TEST(ConfigYaml, FractionalIntegerIsRejected) {
  const std::string path =
      WriteFile(FreshDir("cfg_bad_int") + "/c.yaml", "estimator:\n  max_clones: 1.5\n");
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ":2: estimator.max_clones: expected an integer, got '1.5'"))
      << msg;
}

TEST(ConfigYaml, TwoElementVectorIsRejected) {
  const std::string path =
      WriteFile(FreshDir("cfg_bad_vec") + "/c.yaml", "\nsim:\n  g_N: [0, 9.81]\n");
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ":3: sim.g_N: expected a sequence of 3 numbers")) << msg;
  EXPECT_TRUE(Contains(msg, "a sequence of 2")) << msg;
}

TEST(ConfigYaml, MistypedValuesInSetAreRejected) {
  EXPECT_TRUE(Contains(MessageOf([] { LoadConfig({}, {"estimator.gps.enabled=maybe"}); }),
                       "--set 'estimator.gps.enabled=maybe': estimator.gps.enabled: expected true "
                       "or false"));
  EXPECT_TRUE(Contains(MessageOf([] { LoadConfig({}, {"run.seed=-1"}); }),
                       "run.seed: expected a non-negative integer"));
  EXPECT_TRUE(Contains(MessageOf([] { LoadConfig({}, {"sim.imu.initial_beta_a=[0,x,0]"}); }),
                       "sim.imu.initial_beta_a[1]: expected a number, got 'x'"));
  EXPECT_TRUE(Contains(MessageOf([] { LoadConfig({}, {"estimator.initial=3"}); }),
                       "estimator.initial: expected a mapping"));
  EXPECT_TRUE(Contains(MessageOf([] { LoadConfig({}, {"estimator.initial.p_m"}); }),
                       "--set 'estimator.initial.p_m': expected key=value"));
}

// Every mode-like option is an enum read as one of its words: an unknown word is refused with
// the key, the word and the choices; each word reads back to its own value.
TEST(ConfigYaml, ModeWordsAreReadAsEnumsAndUnknownWordsAreRefusedWithTheChoices) {
  const std::vector<std::pair<std::string, std::string>> keys = {
      {"estimator.visual.mode", EnumChoices<VisualMode>()},
      {"estimator.velocity_error", EnumChoices<VelocityErrorFrame>()},
      {"integrity.mode", EnumChoices<IntegrityMode>()},
      {"navigator.init.mode", EnumChoices<NavInitMode>()},
      {"navigator.zupt.mode", EnumChoices<ZuptMode>()},
      {"run.init_source", EnumChoices<RunInitSource>()},
      {"images.source", EnumChoices<ImageSource>()},
      {"sim.gps.attack.type", EnumChoices<GpsAttackType>()}};
  for (const auto& [key, choices] : keys) {
    // The key by an init-capture: clang 14 (clang-tidy) cannot capture a structured binding.
    const std::string message = MessageOf([&k = key] { LoadConfig({}, {k + "=sometimes"}); });
    EXPECT_TRUE(Contains(message, key + ": expected one of " + choices + ", got 'sometimes'"))
        << message;
  }
  EXPECT_EQ(LoadConfig({}, {"estimator.visual.mode=paper"}).estimator.visual.mode,
            VisualMode::kPaper);
  EXPECT_EQ(LoadConfig({}, {"integrity.mode=baseline"}).integrity.mode, IntegrityMode::kBaseline);
  EXPECT_EQ(LoadConfig({}, {"navigator.zupt.mode=static_start"}).navigator.zupt.mode,
            ZuptMode::kStaticStart);
  EXPECT_EQ(LoadConfig({}, {"sim.gps.attack.type=meaconing"}).sim.gps.attack.type,
            GpsAttackType::kMeaconing);
  EXPECT_EQ(EnumChoices<GpsAttackType>(),
            "none | jump | ramp | freeze | meaconing | tracking | jamming");
}

// Times convert to integer nanoseconds: a time option beyond kMaxConfigSeconds is refused by
// its key instead of overflowing in FromSeconds.
TEST(ConfigYaml, HugeTimesAreRefusedNamingTheKey) {
  for (const char* key : {"sim.trajectory.duration_s", "run.duration_s", "navigator.gps_timeout_s",
                          "navigator.init.static_s", "integrity.readmit_window_s",
                          "sim.gps.attack.start_s", "sim.gps.available_until_s"}) {
    const std::string message = MessageOf([&] { LoadConfig({}, {std::string(key) + "=1e300"}); });
    EXPECT_TRUE(Contains(message, key)) << key << ": " << message;
  }
  const std::string outage = MessageOf([] { LoadConfig({}, {"run.gps_outages=1e300:60"}); });
  EXPECT_TRUE(Contains(outage, "run.gps_outages")) << outage;
}

// yaml-cpp 0.7's LoadAll never returns on some malformed streams (a lone comma line; the fuzz
// input kept as fuzz/corpus/config_fuzz/yaml_cpp_loadall_loop): the reader must answer them.
TEST(ConfigYaml, StreamsThatHangYamlCppLoadAllAreRefused) {
  const std::string dir = FreshDir("cfg_loadall_loop");
  // A comment, then a comma line with bytes that are not UTF-8 and two NULs (16 bytes).
  constexpr char kBinary[] =
      "# c\n,\xb9\xff\x7f\0\0"
      "6.2 x\n";
  for (const std::string& text : {std::string("\n,\n"), std::string("a: 1\n,\n"),
                                  std::string(kBinary, sizeof(kBinary) - 1)}) {
    const std::string path = WriteFile(dir + "/c.yaml", text);
    EXPECT_THROW(LoadConfig({path}, {}), InputError);
  }
  EXPECT_NO_THROW(LoadConfig({WriteFile(dir + "/ok.yaml", "# only a comment\n")}, {}));
  EXPECT_TRUE(Contains(
      MessageOf([&] {
        LoadConfig({WriteFile(dir + "/two.yaml", "run:\n  seed: 1\n---\nrun:\n  seed: 2\n")}, {});
      }),
      "expected one YAML document"));
}

TEST(ConfigYaml, EmptyValueIsReportedAtItsKeyLine) {
  const std::string path =
      WriteFile(FreshDir("cfg_empty_value") + "/c.yaml", "run:\n  seed:\n  estimate_rate_hz: 1\n");
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ":2: run.seed: expected a non-negative integer, got nothing"))
      << msg;
}

TEST(ConfigYaml, QuotedNumberIsNotANumber) {
  const std::string path =
      WriteFile(FreshDir("cfg_quoted") + "/c.yaml", "run:\n  estimate_rate_hz: \"20\"\n");
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ":2: run.estimate_rate_hz: expected a number")) << msg;
}

TEST(ConfigYaml, NegativeNoiseIsRejectedByValidate) {
  const std::string msg =
      MessageOf([] { LoadConfig({}, {"estimator.imu_noise.accel_noise_density=-1"}); });
  EXPECT_TRUE(Contains(msg, "estimator.imu_noise.accel_noise_density")) << msg;
  EXPECT_TRUE(Contains(msg, ">= 0")) << msg;
}

TEST(ConfigYaml, BadSlamLandmarkOptionsAreRejectedByValidate) {
  for (const char* set :
       {"estimator.visual.max_slam_features=-1", "estimator.visual.slam_max_misses=0",
        "estimator.visual.slam_max_relative_sigma=0"}) {
    const std::string msg = MessageOf([&] { LoadConfig({}, {set}); });
    const std::string key = std::string(set).substr(0, std::string(set).find('='));
    EXPECT_TRUE(Contains(msg, key)) << msg;
  }
}

TEST(ConfigYaml, MissingFileIsNamed) {
  const std::string path = FreshDir("cfg_missing") + "/absent.yaml";
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ": cannot open")) << msg;
}

TEST(ConfigYaml, UnparsableYamlNamesFileAndLine) {
  const std::string path =
      WriteFile(FreshDir("cfg_invalid") + "/c.yaml", "run:\n  seed: 1\n  x: [1, 2\n");
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ":")) << msg;
  EXPECT_TRUE(Contains(msg, "invalid YAML")) << msg;
}

TEST(ConfigYaml, DuplicateKeyIsRejected) {
  const std::string path =
      WriteFile(FreshDir("cfg_dup") + "/c.yaml", "run:\n  seed: 1\n  seed: 2\n");
  const std::string msg = MessageOf([&] { LoadConfig({path}, {}); });
  EXPECT_TRUE(Contains(msg, path + ":3: duplicate key 'run.seed'")) << msg;
}

}  // namespace
}  // namespace vigil
