#include "bulk/report_html.h"

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "core/text.h"
#include "core/version.h"

namespace cagemark {

namespace {

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// Kept small and readable without a network: system fonts only, no external stylesheet.
const char* kStyle = R"css(
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:24px;color:#1d2330;background:#fafbfc}
h1{font-size:22px;margin:0 0 4px}
.meta{color:#5a6270;font-size:13px;margin-bottom:16px}
.cards{display:flex;gap:12px;margin:12px 0 20px}
.card{background:#fff;border:1px solid #dde1e6;border-radius:6px;padding:10px 16px;min-width:110px}
.card b{display:block;font-size:22px}
table{border-collapse:collapse;width:100%;background:#fff;font-size:13px}
th,td{border-bottom:1px solid #e4e7eb;padding:6px 8px;text-align:left;vertical-align:top}
th{background:#f0f2f5;position:sticky;top:0}
td.num{font-variant-numeric:tabular-nums;white-space:nowrap}
code{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:12px}
.v{font-weight:600;border-radius:3px;padding:1px 6px;white-space:nowrap}
.v.det{background:#d9f2e3;color:#0b6b34}.v.no{background:#eef0f3;color:#4a5260}.v.err{background:#fbe0e0;color:#9b1c1c}
.reason{color:#6b7280}
figure{margin:8px 0 4px;display:inline-block;background:#fff;border:1px solid #dde1e6;border-radius:6px;padding:6px}
figure img{display:block;width:560px;max-width:100%;height:auto}
figcaption{font-size:12px;color:#4a5260;margin-top:4px}
)css";

}  // namespace

std::string report_files_dir(const std::string& report_path) {
  namespace fs = std::filesystem;
  const fs::path p(report_path);
  return (p.parent_path() / (p.stem().string() + "_files")).string();
}

std::string report_html(const std::vector<SuspectResult>& rows, const BulkVerifySummary& s,
                        const ReportContext& c) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
    << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
    // Nothing may be fetched from a network: only the page's own side files and inline style.
    << "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src file: "
       "data: 'self'; "
       "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\n"
    << "<title>cagemark verification report</title>\n<style>" << kStyle
    << "</style></head>\n<body>\n"
    << "<h1>cagemark verification report</h1>\n<div class=\"meta\">cagemark " << tool_version()
    << " &middot; " << xml_escape(c.references)
    << " &middot; detection threshold: false-alarm probability &lt; " << sci(c.threshold)
    << " (corrected for the records tried)"
    << (c.generated.empty() ? "" : " &middot; " + xml_escape(c.generated))
    << "</div>\n<div class=\"cards\">"
    << "<div class=\"card\"><b id=\"n-suspects\">" << s.suspects << "</b>suspects</div>"
    << "<div class=\"card\"><b id=\"n-detected\">" << s.detected << "</b>detected</div>"
    << "<div class=\"card\"><b id=\"n-not-detected\">" << s.not_detected << "</b>not detected</div>"
    << "<div class=\"card\"><b id=\"n-errors\">" << s.errors << "</b>unreadable</div>"
    << "<div class=\"card\"><b>" << sci(s.elapsed_s) << " s</b>" << s.records
    << " records</div></div>\n"
    << "<table>\n<thead><tr><th>#</th><th>suspect</th><th>verdict</th><th>asset</th><th>recipient</"
       "th>"
    << "<th>message</th><th>false-alarm "
       "p.</th><th>bits</th><th>correspondence</th><th>level</th><th>fit residual</th>"
    << "<th>records tried</th></tr></thead>\n<tbody>\n";
  for (const SuspectResult& r : rows) {
    const Identification& id = r.id;
    const Extraction& e = id.verdict.extraction;
    const bool extracted = !id.verdict.correspondence.empty();
    // Level and residual of a synchronised (tessellated) suspect come from the cage fit; a
    // suspect matched vertex to vertex is the cage itself, its residual the RMS after the fit.
    std::string level = "cage";
    double residual = id.verdict.fit_rms;
    if (id.sync.is_object()) {
      if (id.sync.contains("level"))
        level = id.sync["level"].is_string() ? id.sync["level"].get<std::string>()
                                             : id.sync["level"].dump();
      if (id.sync.contains("residuals") && id.sync["residuals"].is_array() &&
          !id.sync["residuals"].empty())
        residual = id.sync["residuals"].back().get<double>();
    }
    h << "<tr id=\"s" << r.index << "\"><td class=\"num\">" << r.index << "</td><td><code>"
      << xml_escape(r.suspect) << "</code></td>";
    if (r.failed) {
      h << "<td><span class=\"v err\">error</span></td><td colspan=\"9\" class=\"reason\">"
        << xml_escape(exit_code_name(r.error_code)) << ": " << xml_escape(r.error)
        << "</td></tr>\n";
      continue;
    }
    h << "<td><span class=\"v " << (id.detected ? "det\">detected" : "no\">not detected")
      << "</span></td>"
      << "<td>" << (id.detected ? "<code>" + xml_escape(id.asset) + "</code>" : "&ndash;")
      << "</td>"
      << "<td>" << (id.detected && !id.recipient.empty() ? xml_escape(id.recipient) : "&ndash;")
      << "</td>"
      << "<td>" << (id.detected ? "<code>" + bits_to_hex(e.decoded) + "</code>" : "&ndash;")
      << "</td>"
      << "<td class=\"num\">" << sci(id.false_alarm_probability) << "</td>"
      << "<td class=\"num\">"
      << (extracted ? std::to_string(e.bits_matched) + "/" + std::to_string(e.bits_total)
                    : "&ndash;")
      << "</td>"
      << "<td>" << (extracted ? xml_escape(id.verdict.correspondence) : "&ndash;") << "</td>"
      << "<td>" << (extracted ? xml_escape(level) : "&ndash;") << "</td>"
      << "<td class=\"num\">" << (extracted ? sci(residual) : "&ndash;") << "</td>"
      << "<td class=\"num\">" << id.records_tried << "</td></tr>\n";
    if (!id.reason.empty() && !id.detected)
      h << "<tr><td></td><td colspan=\"11\" class=\"reason\">" << xml_escape(id.reason)
        << "</td></tr>\n";
    if (id.detected && (!r.evidence.svg.empty() || !r.evidence.error.empty())) {
      h << "<tr><td></td><td colspan=\"11\">";
      if (!r.evidence.svg.empty())
        h << "<figure><img src=\"" << xml_escape(r.evidence.svg) << "\" alt=\"distance heat map of "
          << xml_escape(r.suspect)
          << "\" width=\"560\" height=\"440\"><figcaption>Distance of the suspect's level-"
          << r.evidence.level << " surface to the reference's: max " << sci(r.evidence.max)
          << ", mean " << sci(r.evidence.mean) << " (fraction of the bounding box). <a href=\""
          << xml_escape(r.evidence.glb)
          << "\">glTF copy with the distance as vertex colours</a></figcaption></figure>";
      else
        h << "<span class=\"reason\">no picture: " << xml_escape(r.evidence.error) << "</span>";
      h << "</td></tr>\n";
    }
  }
  // The one script: after loading, record how many pictures decoded (body data-images="n/m"), so
  // a headless browser check can tell a broken picture from a shown one. The page works without it.
  h << "</tbody></table>\n<script>addEventListener('load',function(){var i=document.images,n=0;"
       "for(var k=0;k<i.length;k++)if(i[k].complete&&i[k].naturalWidth>0)n++;"
       "document.body.setAttribute('data-images',n+'/'+i.length);});</script>\n</body></html>\n";
  return h.str();
}

}  // namespace cagemark
