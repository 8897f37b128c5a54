#include "vigil/io/report_file.h"

#include "vigil/io/io_util.h"

namespace vigil {

void WriteReport(const std::vector<RunRecord>& runs, const ReportOptions& options,
                 const std::string& html_path) {
  const std::string html = BuildReportHtml(runs, options);
  io_detail::OutputFile out(html_path);
  out.stream().write(html.data(), static_cast<std::streamsize>(html.size()));
  out.Close();
}

}  // namespace vigil
