#pragma once
/// \file report_html.h
/// `verify --report report.html`: one static page — inline CSS, a content security policy that
/// forbids any network fetch, one inline script that only counts the decoded pictures — with the
/// summary counts, one row per suspect (verdict, matched asset and recipient, message, false-alarm
/// probability, bits, correspondence and fit residual, the reason when nothing was found, the error
/// when the suspect could not be read), and for each detected suspect its distance heat map (an SVG
/// side file in `report_files/`) with a link to the glTF copy coloured by distance.
#include <string>
#include <vector>

#include "bulk/bulk_verify.h"

namespace cagemark {

struct ReportContext {
  std::string references;  ///< "registry REG (N records)" or "record R"
  double threshold = kDefaultThreshold;
  std::string generated;  ///< UTC time stamp for the page header
};

/// The page's HTML text.
std::string report_html(const std::vector<SuspectResult>& rows, const BulkVerifySummary& summary,
                        const ReportContext& context);

/// Folder of a report's side files: "report.html" → "report_files" (next to it).
std::string report_files_dir(const std::string& report_path);

}  // namespace cagemark
