// Shared pieces of the Python module (vigil_module.cc): the configuration wrapper the other
// bindings take, conversions between Eigen / JSON values and plain Python lists and dicts, and the
// progress callback that lets Ctrl-C stop a run. Plain lists, not numpy arrays: the module then
// imports in any Python 3 (numpy.asarray turns each column into an array at no cost to the
// caller).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <nlohmann/json.hpp>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <string>
#include <vector>

#include "vigil/pipeline/config.h"
#include "vigil/pipeline/run.h"

namespace vigil::python {

namespace py = pybind11;

/// A configuration as the CLI builds one: defaults, then YAML files in order, then `key=value`
/// assignments in order (the last one of a key wins), resolved by LoadConfig and validated after
/// every change. Keeping the recipe (files and assignments) instead of editing the struct means
/// every value goes through the same strict reader, with the same error messages, as
/// `vigil run --config F --set K=V`.
class PyConfig {
 public:
  PyConfig() = default;
  PyConfig(std::vector<std::string> files, std::vector<std::string> sets);

  /// Appends the assignments and resolves; on an error (InputError) the config is unchanged.
  void Set(const std::vector<std::string>& assignments);

  /// The scenario preset the config was made from (Config.for_scenario), empty if none: runs
  /// are named after it, as `vigil run --scenario PRESET` names them.
  const std::string& preset() const { return preset_; }
  void set_preset(std::string preset) { preset_ = std::move(preset); }

  const Config& config() const { return config_; }
  const std::vector<std::string>& files() const { return files_; }
  const std::vector<std::string>& sets() const { return sets_; }

 private:
  std::vector<std::string> files_;
  std::vector<std::string> sets_;
  std::string preset_;
  Config config_;
};

/// The config behind an optional Python argument (None: the defaults).
Config ConfigOrDefault(const PyConfig* config);

// ---- Eigen <-> Python ---------------------------------------------------------------------
py::list ToList(const Eigen::Vector3d& v);
py::list ToList(const Eigen::VectorXd& v);
/// [w, x, y, z] (Hamilton, as the run folder's files write it).
py::list ToList(const Eigen::Quaterniond& q);
/// Row-major nested lists.
py::list ToList(const Eigen::MatrixXd& m);
/// √diag(P), negative entries clamped to 0.
py::list SigmaList(const Eigen::Matrix3d& P);

/// Three numbers from a Python sequence; throws InputError naming `what` otherwise.
Eigen::Vector3d ToVector3(const py::handle& value, const std::string& what);
/// A covariance from σ (one number for every axis, or three) as diag(σ²).
Eigen::Matrix3d CovarianceFromSigma(const py::handle& sigma, const std::string& what);
/// A 3x3 matrix from nested sequences (rows); throws InputError naming `what` otherwise.
Eigen::Matrix3d ToMatrix3(const py::handle& value, const std::string& what);

/// JSON as Python objects; null becomes NaN (the run folder's metrics.json writes a NaN figure as
/// null, so that is the only null the metrics hold).
py::object JsonToPython(const nlohmann::json& j);

/// The progress callback of a run made while the GIL is released: takes the GIL, turns a pending
/// Ctrl-C (or any signal Python raises on) into an exception that stops the run, and calls
/// `progress(fraction)` when it is not None. Signals are checked only on the calling thread (the
/// image pipeline may report progress from its workers).
ProgressFn PythonProgress(const py::object& progress);

/// Simulate() of config.sim with `seed`, with the from_file poses and recorded GPS (sim.gps.file)
/// loaded as `vigil simulate` loads them (bind_data.cc).
std::shared_ptr<Dataset> SimulateDataset(const Config& config, std::uint64_t seed);
/// The poses of the from_file scenario (empty for the others); InputError without a file.
std::vector<PoseSample> LoadScenarioPoses(const Config& config);

// ---- the module's parts (one file each) -----------------------------------------------------
void BindConfig(py::module_& m);
void BindData(py::module_& m);
void BindNavigator(py::module_& m);
void BindRun(py::module_& m);

}  // namespace vigil::python
