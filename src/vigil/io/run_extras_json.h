// The parts of metrics.json that are not flat Metrics fields: the GPS outage figures (arrays, one
// entry per run.gps_outages window), the comparison with a recorded onboard solution, the geodetic
// origin of N and the IMU samples the reader dropped. Written beside the Metrics by
// WriteRunFolder and read back strictly by ReadRunFolder.
//
//   e2d_max_during_outage_m, e2d_end_of_outage_m  [m, per outage; null when nothing compared]
//   outage_start_s, outage_length_s, outage_fixes_masked, outage_fixes_compared
//   onboard_rms_diff_h_m, onboard_rms_diff_v_m, onboard_diff_samples  (when samples > 0)
//   geo_origin: [lat deg, lon deg, WGS-84 height m]                     (when N has one)
//   imu_repeats_dropped                                                 (always)
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vigil/eval/run_record.h"

namespace vigil {

void AddRunExtrasToJson(const RunRecord& record, nlohmann::json& metrics);

/// Reads what AddRunExtrasToJson wrote (each key optional); throws InputError starting with
/// `where` for a key of the wrong type.
void ReadRunExtrasFromJson(const nlohmann::json& metrics, const std::string& where,
                           RunRecord& record);

/// The keys above, for strict readers that refuse unknown keys.
const std::vector<std::string>& RunExtrasJsonKeys();

}  // namespace vigil
