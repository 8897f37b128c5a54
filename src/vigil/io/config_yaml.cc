#include "vigil/io/config_yaml.h"

#include <Eigen/Core>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fmt/format.h>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <type_traits>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include "vigil/core/enum_names.h"
#include "vigil/core/error.h"
#include "vigil/io/io_util.h"

namespace vigil {
namespace {

/// Where a YAML node came from: a file (messages give file:line) or one --set assignment.
struct Source {
  std::string name;
  bool is_set = false;

  std::string At(const YAML::Mark& mark) const {
    if (is_set || mark.is_null() || mark.line < 0) return name;
    return name + ":" + std::to_string(mark.line + 1);
  }
};

/// The place a value is reported at: its own line, or its key's when the value is empty.
struct Where {
  const Source& src;
  YAML::Mark mark;
  std::string Text() const { return src.At(mark); }
};

/// Plain (unquoted) scalar text, or throws naming the key.
std::string PlainScalar(const YAML::Node& node, const Where& at, const std::string& key,
                        const char* expected) {
  if (!node.IsScalar() || node.Tag() == "!") {
    std::string got = node.IsNull()       ? "nothing"
                      : node.IsSequence() ? "a sequence"
                      : node.IsMap()      ? "a mapping"
                                          : "the quoted string '" + node.Scalar() + "'";
    throw InputError(at.Text() + ": " + key + ": expected " + expected + ", got " + got);
  }
  std::string s = node.Scalar();
  if (!s.empty() && s[0] == '+') s.erase(0, 1);  // YAML allows a leading '+'; from_chars does not
  return s;
}

template <class T>
bool ParseWhole(const std::string& s, T& value) {
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  return !s.empty() && ec == std::errc() && ptr == s.data() + s.size();
}

double ParseDouble(const YAML::Node& node, const Where& at, const std::string& key) {
  const std::string s = PlainScalar(node, at, key, "a number");
  if (s == ".inf" || s == ".Inf" || s == ".INF") return std::numeric_limits<double>::infinity();
  if (s == "-.inf" || s == "-.Inf" || s == "-.INF") return -std::numeric_limits<double>::infinity();
  if (s == ".nan" || s == ".NaN" || s == ".NAN") return std::numeric_limits<double>::quiet_NaN();
  double value = 0.0;
  if (!ParseWhole(s, value)) {
    throw InputError(at.Text() + ": " + key + ": expected a number, got '" + node.Scalar() + "'");
  }
  return value;
}

void Read(const YAML::Node& node, const Where& at, const std::string& key, double& field) {
  field = ParseDouble(node, at, key);
}

void Read(const YAML::Node& node, const Where& at, const std::string& key, int& field) {
  const std::string s = PlainScalar(node, at, key, "an integer");
  if (!ParseWhole(s, field)) {
    throw InputError(at.Text() + ": " + key + ": expected an integer, got '" + node.Scalar() + "'");
  }
}

void Read(const YAML::Node& node, const Where& at, const std::string& key, std::uint64_t& field) {
  const std::string s = PlainScalar(node, at, key, "a non-negative integer");
  if (!ParseWhole(s, field)) {
    throw InputError(at.Text() + ": " + key + ": expected a non-negative integer, got '" +
                     node.Scalar() + "'");
  }
}

void Read(const YAML::Node& node, const Where& at, const std::string& key, bool& field) {
  const std::string s = PlainScalar(node, at, key, "true or false");
  if (s == "true" || s == "True" || s == "TRUE") {
    field = true;
  } else if (s == "false" || s == "False" || s == "FALSE") {
    field = false;
  } else {
    throw InputError(at.Text() + ": " + key + ": expected true or false, got '" + node.Scalar() +
                     "'");
  }
}

void Read(const YAML::Node& node, const Where& at, const std::string& key, std::string& field) {
  if (node.IsNull()) {
    field.clear();
  } else if (node.IsScalar()) {
    field = node.Scalar();
  } else {
    throw InputError(at.Text() + ": " + key + ": expected a string, got " +
                     (node.IsSequence() ? "a sequence" : "a mapping"));
  }
}

template <NamedEnum E>
void Read(const YAML::Node& node, const Where& at, const std::string& key, E& field) {
  const std::optional<E> value =
      node.IsScalar() ? EnumFromString<E>(node.Scalar()) : std::optional<E>();
  if (!value) {
    const std::string got = node.IsScalar()     ? "'" + node.Scalar() + "'"
                            : node.IsNull()     ? std::string("nothing")
                            : node.IsSequence() ? std::string("a sequence")
                                                : std::string("a mapping");
    throw InputError(at.Text() + ": " + key + ": expected one of " + EnumChoices<E>() + ", got " +
                     got);
  }
  field = *value;
}

void Read(const YAML::Node& node, const Where& at, const std::string& key, Eigen::Vector3d& field) {
  if (!node.IsSequence() || node.size() != 3) {
    const std::string got = node.IsSequence()
                                ? "a sequence of " + std::to_string(node.size())
                                : (node.IsScalar() ? "'" + node.Scalar() + "'" : "no sequence");
    throw InputError(at.Text() + ": " + key +
                     ": expected a sequence of 3 numbers like [0, 0, 9.81], got " + got);
  }
  Eigen::Vector3d value;
  for (int i = 0; i < 3; ++i) {
    const YAML::Node element = node[static_cast<std::size_t>(i)];
    value[i] =
        ParseDouble(element, Where{at.src, element.Mark()}, key + "[" + std::to_string(i) + "]");
  }
  field = value;
}

/// Reads one YAML mapping onto an options struct through its Visit(); then Finish() rejects the
/// keys no field claimed.
class Loader {
 public:
  Loader(const YAML::Node& map, const Source& src, std::string prefix)
      : src_(src), prefix_(std::move(prefix)) {
    for (const auto& kv : map) {
      if (!kv.first.IsScalar()) {
        throw InputError(src_.At(kv.first.Mark()) + ": keys under '" + Level() +
                         "' must be plain names");
      }
      const std::string name = kv.first.Scalar();
      for (const Entry& e : entries_) {
        if (e.name == name) {
          throw InputError(src_.At(kv.first.Mark()) + ": duplicate key '" + Path(name) +
                           "' (first at " + src_.At(e.key_mark) + ")");
        }
      }
      entries_.push_back({name, kv.first.Mark(), kv.second, false});
    }
  }

  template <class T>
  void operator()(const char* name, T& field, const char* /*doc*/) {
    known_.emplace_back(name);
    for (Entry& e : entries_) {
      if (e.name != name) continue;
      e.used = true;
      ReadField(e.value, e.value.IsNull() ? e.key_mark : e.value.Mark(), Path(name), field);
      return;
    }
  }

  void Finish() const {
    for (const Entry& e : entries_) {
      if (e.used) continue;
      throw InputError(
          src_.At(e.key_mark) + ": unknown key '" + Path(e.name) +
          "' (known keys at this level: " + fmt::format("{}", fmt::join(known_, ", ")) + ")");
    }
  }

  /// Overlays a mapping (or nothing, for an empty document) onto `options`.
  template <class T>
  static void Apply(const YAML::Node& node, const Source& src, const std::string& path,
                    T& options) {
    if (node.IsNull()) return;
    if (!node.IsMap()) {
      throw InputError(src.At(node.Mark()) + ": " + (path.empty() ? "the top level" : path) +
                       ": expected a mapping of keys");
    }
    Loader loader(node, src, path);
    options.Visit(loader);
    loader.Finish();
  }

 private:
  struct Entry {
    std::string name;
    YAML::Mark key_mark;
    YAML::Node value;
    bool used;
  };

  template <class T>
  void ReadField(const YAML::Node& node, const YAML::Mark& mark, const std::string& path,
                 T& field) {
    if constexpr (requires(T & t, Loader & l) { t.Visit(l); }) {
      Apply(node, src_, path, field);
    } else {
      Read(node, Where{src_, mark}, path, field);
    }
  }

  std::string Path(const std::string& name) const {
    return prefix_.empty() ? name : prefix_ + "." + name;
  }
  std::string Level() const { return prefix_.empty() ? "the top level" : prefix_; }

  const Source& src_;
  std::string prefix_;
  std::vector<Entry> entries_;
  std::vector<std::string> known_;
};

/// Parses and discards: what counting the documents of a stream needs.
class DiscardEvents : public YAML::EventHandler {
 public:
  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t,
                const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
};

void ApplyText(const std::string& text, const Source& src, Config& config) {
  // Not YAML::LoadAll: in yaml-cpp 0.7 it loops forever, allocating, on some malformed streams
  // (a document that fails to parse is reported again and again; found by fuzz/config_fuzz.cc).
  // The documents are counted with a bounded parse instead: a second one is an error anyway.
  YAML::Node doc;
  int documents = 0;
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    DiscardEvents discard;
    while (documents < 2 && parser.HandleNextDocument(discard)) ++documents;
    if (documents == 1) doc = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(src.At(e.mark) + ": invalid YAML: " + e.msg);
  }
  if (documents > 1) {
    throw InputError(src.name +
                     ": expected one YAML document, found a second (or a stream that does not "
                     "split into documents)");
  }
  if (documents == 0) return;
  Loader::Apply(doc, src, "", config);
}

void ApplySet(const std::string& assignment, Config& config) {
  const Source src{"--set '" + assignment + "'", true};
  const auto eq = assignment.find('=');
  if (eq == std::string::npos) throw InputError(src.name + ": expected key=value");
  const std::string key = assignment.substr(0, eq);
  std::vector<std::string> parts;
  std::stringstream ks(key);
  for (std::string part; std::getline(ks, part, '.');) parts.push_back(part);
  if (key.empty() || key.back() == '.' ||
      std::any_of(parts.begin(), parts.end(), [](const auto& p) {
        return p.empty() || p.find_first_of(" \t") != std::string::npos;
      })) {
    throw InputError(src.name + ": '" + key + "' is not a dotted key like estimator.initial.p_m");
  }
  YAML::Node node;
  try {
    node = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw InputError(src.name + ": invalid YAML value: " + e.msg);
  }
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    YAML::Node level(YAML::NodeType::Map);
    level[*it] = node;
    node = level;
  }
  Loader::Apply(node, src, "", config);
}

std::string QuoteYaml(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          out += fmt::format("\\x{:02x}", static_cast<unsigned char>(c));
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string YamlNumber(double x) {
  if (std::isnan(x)) return ".nan";
  if (std::isinf(x)) return x > 0 ? ".inf" : "-.inf";
  return io_detail::Num(x);
}

std::string ScalarText(double x) { return YamlNumber(x); }
std::string ScalarText(int x) { return std::to_string(x); }
std::string ScalarText(std::uint64_t x) { return std::to_string(x); }
std::string ScalarText(bool x) { return x ? "true" : "false"; }
std::string ScalarText(const std::string& x) { return QuoteYaml(x); }
template <NamedEnum E>
std::string ScalarText(E x) {
  return std::string(ToString(x));
}
std::string ScalarText(const Eigen::Vector3d& x) {
  return "[" + YamlNumber(x[0]) + ", " + YamlNumber(x[1]) + ", " + YamlNumber(x[2]) + "]";
}

/// Writes every field of an options struct as "name: value  # doc", nesting structs.
class Dumper {
 public:
  Dumper(std::string& out, int indent) : out_(out), indent_(indent) {}

  template <class T>
  void operator()(const char* name, T& field, const char* doc) {
    const std::string pad(static_cast<std::size_t>(indent_), ' ');
    if constexpr (requires(T & t, Dumper & d) { t.Visit(d); }) {
      out_ += pad + name + ":  # " + doc + "\n";
      Dumper inner(out_, indent_ + 2);
      field.Visit(inner);
    } else {
      out_ += pad + name + ": " + ScalarText(field) + "  # " + doc + "\n";
    }
  }

 private:
  std::string& out_;
  int indent_;
};

}  // namespace

Config LoadConfig(const std::vector<std::string>& yaml_files,
                  const std::vector<std::string>& sets) {
  Config config;
  for (const std::string& path : yaml_files) {
    std::ifstream in(path);
    if (!in) throw InputError(path + ": cannot open config file");
    std::stringstream text;
    text << in.rdbuf();
    if (in.bad()) throw InputError(path + ": read error");
    ApplyText(text.str(), Source{path, false}, config);
  }
  for (const std::string& assignment : sets) ApplySet(assignment, config);
  config.Validate();
  return config;
}

std::string DumpConfig(const Config& config) {
  Config copy = config;  // Visit() is non-const: it serves loading and dumping alike
  std::string out = "# vigil configuration, fully resolved (comments give each field's unit)\n";
  Dumper dumper(out, 0);
  copy.Visit(dumper);
  return out;
}

}  // namespace vigil
