// The Python module `vigil`: the module itself, its exception and the conversions shared by the
// bindings (bindings.h). The parts are in bind_config.cc (Config, scenario presets), bind_data.cc
// (Dataset, read_dataset, simulate), bind_run.cc (runs, metrics, run folders) and
// bind_navigator.cc (the streaming Navigator).
#include <cmath>
#include <limits>
#include <memory>
#include <pybind11/pybind11.h>
#include <thread>

#include "bindings.h"
#include "vigil/core/error.h"

namespace vigil::python {

Config ConfigOrDefault(const PyConfig* config) { return config ? config->config() : Config{}; }

py::list ToList(const Eigen::Vector3d& v) {
  py::list out;
  for (int i = 0; i < 3; ++i) out.append(v[i]);
  return out;
}

py::list ToList(const Eigen::VectorXd& v) {
  py::list out;
  for (Eigen::Index i = 0; i < v.size(); ++i) out.append(v[i]);
  return out;
}

py::list ToList(const Eigen::Quaterniond& q) {
  py::list out;
  out.append(q.w());
  out.append(q.x());
  out.append(q.y());
  out.append(q.z());
  return out;
}

py::list ToList(const Eigen::MatrixXd& m) {
  py::list rows;
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    py::list row;
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.append(m(r, c));
    rows.append(row);
  }
  return rows;
}

py::list SigmaList(const Eigen::Matrix3d& P) {
  return ToList(Eigen::Vector3d(P.diagonal().cwiseMax(0.0).cwiseSqrt()));
}

Eigen::Vector3d ToVector3(const py::handle& value, const std::string& what) {
  if (py::isinstance<py::str>(value) || !py::isinstance<py::sequence>(value) ||
      py::len(value) != 3) {
    throw InputError(what + ": expected a sequence of 3 numbers");
  }
  const py::sequence s = py::reinterpret_borrow<py::sequence>(value);
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    try {
      v[i] = s[static_cast<std::size_t>(i)].cast<double>();
    } catch (const py::cast_error&) {
      throw InputError(what + "[" + std::to_string(i) + "]: expected a number");
    }
  }
  return v;
}

Eigen::Matrix3d CovarianceFromSigma(const py::handle& sigma, const std::string& what) {
  Eigen::Vector3d s;
  if (py::isinstance<py::float_>(sigma) || py::isinstance<py::int_>(sigma)) {
    s.setConstant(sigma.cast<double>());
  } else {
    s = ToVector3(sigma, what);
  }
  return s.cwiseAbs2().asDiagonal();
}

Eigen::Matrix3d ToMatrix3(const py::handle& value, const std::string& what) {
  if (py::isinstance<py::str>(value) || !py::isinstance<py::sequence>(value) ||
      py::len(value) != 3) {
    throw InputError(what + ": expected 3 rows of 3 numbers");
  }
  const py::sequence rows = py::reinterpret_borrow<py::sequence>(value);
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    m.row(r) = ToVector3(rows[static_cast<std::size_t>(r)], what + "[" + std::to_string(r) + "]");
  }
  return m;
}

py::object JsonToPython(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null:
      return py::float_(std::numeric_limits<double>::quiet_NaN());
    case nlohmann::json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return py::int_(j.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float:
      return py::float_(j.get<double>());
    case nlohmann::json::value_t::string:
      return py::str(j.get<std::string>());
    case nlohmann::json::value_t::array: {
      py::list out;
      for (const auto& e : j) out.append(JsonToPython(e));
      return out;
    }
    case nlohmann::json::value_t::object: {
      py::dict out;
      for (const auto& [key, value] : j.items()) out[py::str(key)] = JsonToPython(value);
      return out;
    }
    default:  // binary and discarded values: never in what vigil writes
      return py::none();
  }
}

ProgressFn PythonProgress(const py::object& progress) {
  const std::thread::id caller = std::this_thread::get_id();
  // The library may copy the callback while the GIL is released: copies share this holder, so
  // that only the GIL-holding deleter touches the Python object's reference count.
  const std::shared_ptr<py::object> callback(new py::object(progress), [](py::object* p) {
    py::gil_scoped_acquire gil;
    delete p;
  });
  return [callback, caller](double fraction) {
    py::gil_scoped_acquire gil;
    if (std::this_thread::get_id() == caller && PyErr_CheckSignals() != 0) {
      throw py::error_already_set();
    }
    if (!callback->is_none()) (*callback)(fraction);
  };
}

}  // namespace vigil::python

PYBIND11_MODULE(vigil, m) {
  using namespace vigil::python;
  m.doc() =
      "vigil: GPS-denied navigation for fixed-wing UAVs (error-state Kalman filter fusing IMU,\n"
      "camera, GPS and air data).\n\n"
      "Conventions everywhere: N is the local navigation frame (NED in simulated flights and\n"
      "geodetic logs, z-up in EuRoC data; its gravity g_N says which), B the body/IMU frame\n"
      "(FRD: x forward, y right, z down); positions in m, velocities in m/s, angles in rad,\n"
      "times t_ns as integer nanoseconds. Vectors are lists [x, y, z], quaternions q_BN\n"
      "(world -> body, Hamilton) [w, x, y, z], matrices nested lists of rows; a column of\n"
      "samples is a list, ready for numpy.asarray.\n\n"
      "Main entry points: Config, run_scenario, run_dataset, read_dataset, simulate, run,\n"
      "evaluate, read_run_folder, Navigator. Bad input (a config key, a file, a value) raises\n"
      "vigil.InputError (a ValueError) with the library's message.";
  // InputError names the file, line or key at fault: a ValueError in Python, with that message.
  py::register_exception<vigil::InputError>(m, "InputError", PyExc_ValueError);
  m.attr("__version__") = VIGIL_VERSION;
  BindConfig(m);
  BindData(m);
  BindRun(m);
  BindNavigator(m);
}
