#include "vigil/io/run_extras_json.h"

#include <cmath>
#include <limits>

#include "vigil/core/error.h"

namespace vigil {
namespace {

nlohmann::json Number(double x) {
  return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
}

nlohmann::json Numbers(const std::vector<double>& xs) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : xs) a.push_back(Number(x));
  return a;
}

double ReadNumber(const nlohmann::json& v, const std::string& where) {
  if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!v.is_number()) throw InputError(where + ": expected a number or null, got " + v.dump());
  return v.get<double>();
}

std::vector<double> ReadNumbers(const nlohmann::json& j, const char* key,
                                const std::string& where) {
  std::vector<double> out;
  if (!j.contains(key)) return out;
  const nlohmann::json& a = j.at(key);
  if (!a.is_array()) throw InputError(where + ": " + key + ": expected an array, got " + a.dump());
  for (const nlohmann::json& v : a) out.push_back(ReadNumber(v, where + ": " + key));
  return out;
}

std::vector<int> ToInts(const std::vector<double>& xs, const char* key, const std::string& where) {
  std::vector<int> out;
  for (double x : xs) {
    if (!(x == std::floor(x)) || x < 0) throw InputError(where + ": " + key + ": expected counts");
    out.push_back(static_cast<int>(x));
  }
  return out;
}

}  // namespace

const std::vector<std::string>& RunExtrasJsonKeys() {
  static const std::vector<std::string> keys = {"e2d_max_during_outage_m",
                                                "e2d_end_of_outage_m",
                                                "outage_start_s",
                                                "outage_length_s",
                                                "outage_fixes_masked",
                                                "outage_fixes_compared",
                                                "onboard_rms_diff_h_m",
                                                "onboard_rms_diff_v_m",
                                                "onboard_diff_samples",
                                                "geo_origin",
                                                "imu_repeats_dropped",
                                                "aux_final",
                                                "onboard_rms_diff_yaw_deg",
                                                "onboard_mean_diff_yaw_deg",
                                                "mag_axes",
                                                "mag_axes_decided_s"};
  return keys;
}

void AddRunExtrasToJson(const RunRecord& r, nlohmann::json& j) {
  if (!r.outage.empty()) {
    j["e2d_max_during_outage_m"] = Numbers(r.outage.e2d_max_m);
    j["e2d_end_of_outage_m"] = Numbers(r.outage.e2d_end_m);
    j["outage_start_s"] = Numbers(r.outage.start_s);
    j["outage_length_s"] = Numbers(r.outage.length_s);
    j["outage_fixes_masked"] = r.outage.fixes_masked;
    j["outage_fixes_compared"] = r.outage.fixes_compared;
  }
  if (r.onboard.samples > 0) {
    j["onboard_rms_diff_h_m"] = Number(r.onboard.rms_h_m);
    j["onboard_rms_diff_v_m"] = Number(r.onboard.rms_v_m);
    j["onboard_diff_samples"] = r.onboard.samples;
    j["onboard_rms_diff_yaw_deg"] = Number(r.onboard.rms_yaw_deg);
    j["onboard_mean_diff_yaw_deg"] = Number(r.onboard.mean_yaw_deg);
  }
  if (!r.mag_axes.empty()) {
    j["mag_axes"] = r.mag_axes;
    j["mag_axes_decided_s"] = Number(r.mag_axes_decided_s);
  }
  if (!r.aux_final.empty()) {
    nlohmann::json a = nlohmann::json::object();
    for (const AuxEstimate& e : r.aux_final) {
      a[e.name] = {{"value", Numbers(e.value)}, {"sigma", Numbers(e.sigma)}};
    }
    j["aux_final"] = a;
  }
  if (r.geo_origin) {
    j["geo_origin"] = {r.geo_origin->lat_deg, r.geo_origin->lon_deg, r.geo_origin->h_m};
  }
  j["imu_repeats_dropped"] = r.imu_repeats_dropped;
}

void ReadRunExtrasFromJson(const nlohmann::json& j, const std::string& where, RunRecord& r) {
  r.outage = OutageMetrics{};
  r.outage.e2d_max_m = ReadNumbers(j, "e2d_max_during_outage_m", where);
  r.outage.e2d_end_m = ReadNumbers(j, "e2d_end_of_outage_m", where);
  r.outage.start_s = ReadNumbers(j, "outage_start_s", where);
  r.outage.length_s = ReadNumbers(j, "outage_length_s", where);
  r.outage.fixes_masked =
      ToInts(ReadNumbers(j, "outage_fixes_masked", where), "outage_fixes_masked", where);
  r.outage.fixes_compared =
      ToInts(ReadNumbers(j, "outage_fixes_compared", where), "outage_fixes_compared", where);
  const std::size_t n = r.outage.start_s.size();
  if (r.outage.e2d_max_m.size() != n || r.outage.e2d_end_m.size() != n ||
      r.outage.length_s.size() != n || r.outage.fixes_masked.size() != n ||
      r.outage.fixes_compared.size() != n) {
    throw InputError(where + ": the outage arrays differ in length");
  }
  r.onboard = OnboardComparison{};
  if (j.contains("onboard_diff_samples")) {
    const nlohmann::json& s = j.at("onboard_diff_samples");
    if (!s.is_number_integer()) {
      throw InputError(where + ": onboard_diff_samples: expected an integer");
    }
    r.onboard.samples = s.get<int>();
    r.onboard.rms_h_m = ReadNumber(j.value("onboard_rms_diff_h_m", nlohmann::json()),
                                   where + ": onboard_rms_diff_h_m");
    r.onboard.rms_v_m = ReadNumber(j.value("onboard_rms_diff_v_m", nlohmann::json()),
                                   where + ": onboard_rms_diff_v_m");
    r.onboard.rms_yaw_deg = ReadNumber(j.value("onboard_rms_diff_yaw_deg", nlohmann::json()),
                                       where + ": onboard_rms_diff_yaw_deg");
    r.onboard.mean_yaw_deg = ReadNumber(j.value("onboard_mean_diff_yaw_deg", nlohmann::json()),
                                        where + ": onboard_mean_diff_yaw_deg");
  }
  r.mag_axes.clear();
  r.mag_axes_decided_s = std::numeric_limits<double>::quiet_NaN();
  if (j.contains("mag_axes")) {
    const nlohmann::json& v = j.at("mag_axes");
    if (!v.is_string()) throw InputError(where + ": mag_axes: expected a string");
    r.mag_axes = v.get<std::string>();
    r.mag_axes_decided_s =
        ReadNumber(j.value("mag_axes_decided_s", nlohmann::json()), where + ": mag_axes_decided_s");
  }
  r.aux_final.clear();
  if (j.contains("aux_final")) {
    const nlohmann::json& a = j.at("aux_final");
    if (!a.is_object()) throw InputError(where + ": aux_final: expected an object");
    for (const auto& [name, e] : a.items()) {
      const std::string w = where + ": aux_final." + name;
      if (!e.is_object()) throw InputError(w + ": expected {value, sigma}");
      AuxEstimate x;
      x.name = name;
      x.value = ReadNumbers(e, "value", w);
      x.sigma = ReadNumbers(e, "sigma", w);
      if (x.value.size() != x.sigma.size()) throw InputError(w + ": value and sigma differ");
      r.aux_final.push_back(std::move(x));
    }
  }
  if (j.contains("geo_origin")) {
    const std::vector<double> o = ReadNumbers(j, "geo_origin", where);
    if (o.size() != 3) throw InputError(where + ": geo_origin: expected [lat, lon, h]");
    r.geo_origin = GeodeticPoint{o[0], o[1], o[2]};
  }
  if (j.contains("imu_repeats_dropped")) {
    const nlohmann::json& v = j.at("imu_repeats_dropped");
    if (!v.is_number_integer()) {
      throw InputError(where + ": imu_repeats_dropped: expected an integer");
    }
    r.imu_repeats_dropped = v.get<int>();
  }
}

}  // namespace vigil
