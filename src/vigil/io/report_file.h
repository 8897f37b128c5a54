// Writes the run report (eval/report.h builds the page; the core library does no file I/O).
#pragma once

#include <string>
#include <vector>

#include "vigil/eval/report.h"

namespace vigil {

/// Builds the page (BuildReportHtml) and writes it to `html_path`; throws InputError naming the
/// path when it cannot be written.
void WriteReport(const std::vector<RunRecord>& runs, const ReportOptions& options,
                 const std::string& html_path);

}  // namespace vigil
