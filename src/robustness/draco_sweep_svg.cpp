// SVG of the compression sweep: fraction of trials whose whole message came back, against the
// position bits, finest on the left (as the sweep runs), one line per variant and attack.
#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>

#include "core/text.h"
#include "robustness/draco_sweep.h"

namespace cagemark {

namespace {

const char* kSweepColours[] = {"#d55e00", "#0072b2", "#009e73", "#cc79a7"};

}  // namespace

std::string draco_sweep_svg(const DracoSweepResult& r, const std::string& asset,
                            const std::string& cage) {
  std::map<std::pair<std::string, std::string>, std::vector<std::pair<int, double>>> lines;
  std::vector<std::pair<std::string, std::string>> order;
  int bmin = 64, bmax = 0;
  for (const auto& row : r.rows) {
    if (row.asset != asset || row.cage != cage) continue;
    const auto key = std::make_pair(row.variant, row.attack);
    if (!lines.count(key)) order.push_back(key);
    lines[key].push_back({row.bits, 100.0 * row.decoded_fraction});
    bmin = std::min(bmin, row.bits);
    bmax = std::max(bmax, row.bits);
  }
  if (bmax <= bmin) bmax = bmin + 1;
  const double W = 760, H = 440, L = 70, R = 270, T = 40, B = 60, pw = W - L - R, ph = H - T - B;
  auto X = [&](int b) { return L + (bmax - b) / double(bmax - bmin) * pw; };
  auto Y = [&](double y) { return T + (100 - y) / 100 * ph; };
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << L << "\" y=\"22\" font-size=\"14\" font-weight=\"bold\">"
    << xml_escape(asset) << " " << xml_escape(cage) << ": whole " << r.bits
    << "-bit message decoded, " << r.trials << " trials</text>\n";
  for (int i = 0; i <= 5; ++i) {
    const double y = 20.0 * i;
    s << "<line x1=\"" << L << "\" x2=\"" << L + pw << "\" y1=\"" << Y(y) << "\" y2=\"" << Y(y)
      << "\" stroke=\"#dddddd\"/><text x=\"" << L - 8 << "\" y=\"" << Y(y) + 4
      << "\" text-anchor=\"end\">" << y << "</text>\n";
  }
  for (int b = bmin; b <= bmax; ++b)
    s << "<text x=\"" << X(b) << "\" y=\"" << T + ph + 18 << "\" text-anchor=\"middle\">" << b
      << "</text>\n";
  s << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << pw << "\" height=\"" << ph
    << "\" fill=\"none\" stroke=\"black\"/>\n"
    << "<text x=\"" << L + pw / 2 << "\" y=\"" << H - 15
    << "\" text-anchor=\"middle\">position quantisation (bits); Draco solid, KHR_mesh_quantization "
       "dashed</text>\n"
    << "<text transform=\"translate(18," << T + ph / 2
    << ") rotate(-90)\" text-anchor=\"middle\">trials decoded (%)</text>\n";
  std::vector<std::string> variants;
  for (const auto& k : order)
    if (std::find(variants.begin(), variants.end(), k.first) == variants.end())
      variants.push_back(k.first);
  for (std::size_t i = 0; i < order.size(); ++i) {
    auto pts = lines[order[i]];
    std::sort(pts.begin(), pts.end());
    const std::size_t vi = static_cast<std::size_t>(
        std::find(variants.begin(), variants.end(), order[i].first) - variants.begin());
    const char* colour = kSweepColours[vi % 4];
    const bool dashed = order[i].second != "draco";
    const std::string dash = dashed ? " stroke-dasharray=\"6,3\"" : "";
    s << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\"" << dash
      << " points=\"";
    for (auto& p : pts) s << X(p.first) << "," << Y(p.second) << " ";
    s << "\"/>\n";
    for (auto& p : pts)
      s << "<circle cx=\"" << X(p.first) << "\" cy=\"" << Y(p.second) << "\" r=\"3\" fill=\""
        << colour << "\"/>\n";
    const double ly = T + 10 + 20.0 * static_cast<double>(i);
    s << "<line x1=\"" << L + pw + 15 << "\" x2=\"" << L + pw + 45 << "\" y1=\"" << ly << "\" y2=\""
      << ly << "\" stroke=\"" << colour << "\" stroke-width=\"2\"" << dash << "/><text x=\""
      << L + pw + 50 << "\" y=\"" << ly + 4 << "\">" << xml_escape(order[i].first) << ", "
      << xml_escape(order[i].second) << "</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

}  // namespace cagemark
