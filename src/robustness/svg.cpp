// SVG line plots of the bench, in the layout of the paper's Figs. 11–13: correlation (%) on the
// y axis, attack strength on the x axis, one line per variant. Plain SVG 1.1, no scripts.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "attacks/registry.h"
#include "robustness/bench.h"

namespace cagemark {

namespace {

const char* kColours[] = {"#999999", "#e69f00", "#56b4e9", "#d55e00",
                          "#009e73", "#cc79a7", "#0072b2", "#000000"};
const char* kDashes[] = {"6,3", "6,3", "", "", "2,2", "2,2", ""};

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::string attack_label(const std::string& a) {
  const AttackSpec* spec = find_attack(a);
  return spec && spec->plot_label ? spec->plot_label : a;
}

}  // namespace

std::string bench_svg(const BenchResult& r, const std::string& cage, const std::string& attack) {
  std::map<std::string, std::vector<std::pair<double, double>>> lines;
  std::vector<std::string> order;
  double xmin = 1e300, xmax = -1e300, ymin = 100;
  for (const BenchRow& row : r.rows) {
    if (row.cage != cage || row.attack != attack) continue;
    if (!lines.count(row.variant)) order.push_back(row.variant);
    lines[row.variant].push_back({row.strength, row.mean_correlation});
    xmin = std::min(xmin, row.strength);
    xmax = std::max(xmax, row.strength);
    ymin = std::min(ymin, row.mean_correlation);
  }
  const double W = 720, H = 440, L = 70, R = 230, T = 40, B = 60;
  const double pw = W - L - R, ph = H - T - B;
  // y from a round value below the lowest mean to 100 (the paper's figures zoom the same way).
  double y0 = std::min(90.0, std::floor(ymin / 10.0) * 10.0);
  if (100 - y0 > 50) y0 = 100 - 20 * std::ceil((100 - y0) / 20);
  if (y0 < -100) y0 = -100;
  const bool reverse_x = attack == "quantize";  // fewer bits = stronger attack, to the right
  if (xmax <= xmin) xmax = xmin + 1;
  auto X = [&](double x) {
    double t = (x - xmin) / (xmax - xmin);
    if (reverse_x) t = 1 - t;
    return L + t * pw;
  };
  auto Y = [&](double y) { return T + (100 - y) / (100 - y0) * ph; };
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << L << "\" y=\"22\" font-size=\"14\" font-weight=\"bold\">" << cage << ": "
    << attack << " — mean correlation over " << (r.rows.empty() ? 0 : r.rows[0].trials)
    << " trials</text>\n";
  const double step = (100 - y0) <= 50 ? 10 : 20;
  for (double y = 100; y >= y0 - 1e-9; y -= step) {
    s << "<line x1=\"" << L << "\" x2=\"" << L + pw << "\" y1=\"" << Y(y) << "\" y2=\"" << Y(y)
      << "\" stroke=\"#dddddd\"/>\n"
      << "<text x=\"" << L - 8 << "\" y=\"" << Y(y) + 4 << "\" text-anchor=\"end\">" << num(y)
      << "</text>\n";
  }
  std::vector<double> xs;
  for (auto& [name, pts] : lines)
    for (auto& p : pts) xs.push_back(p.first);
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  for (double x : xs)
    s << "<line x1=\"" << X(x) << "\" x2=\"" << X(x) << "\" y1=\"" << T << "\" y2=\"" << T + ph
      << "\" stroke=\"#eeeeee\"/>\n"
      << "<text x=\"" << X(x) << "\" y=\"" << T + ph + 18 << "\" text-anchor=\"middle\">" << num(x)
      << "</text>\n";
  s << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << pw << "\" height=\"" << ph
    << "\" fill=\"none\" stroke=\"black\"/>\n"
    << "<text x=\"" << L + pw / 2 << "\" y=\"" << H - 15 << "\" text-anchor=\"middle\">"
    << attack_label(attack) << "</text>\n"
    << "<text transform=\"translate(18," << T + ph / 2
    << ") rotate(-90)\" text-anchor=\"middle\">correlation (%)</text>\n";
  for (std::size_t i = 0; i < order.size(); ++i) {
    auto pts = lines[order[i]];
    std::sort(pts.begin(), pts.end());
    const char* colour = kColours[i % 8];
    const char* dash = kDashes[i % 7];
    s << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\""
      << (*dash ? std::string(" stroke-dasharray=\"") + dash + "\"" : std::string())
      << " points=\"";
    for (auto& p : pts) s << X(p.first) << "," << Y(std::max(p.second, y0)) << " ";
    s << "\"/>\n";
    for (auto& p : pts)
      s << "<circle cx=\"" << X(p.first) << "\" cy=\"" << Y(std::max(p.second, y0))
        << "\" r=\"3\" fill=\"" << colour << "\"/>\n";
    const double ly = T + 10 + 20.0 * static_cast<double>(i);
    s << "<line x1=\"" << L + pw + 15 << "\" x2=\"" << L + pw + 45 << "\" y1=\"" << ly << "\" y2=\""
      << ly << "\" stroke=\"" << colour << "\" stroke-width=\"2\""
      << (*dash ? std::string(" stroke-dasharray=\"") + dash + "\"" : std::string()) << "/>\n"
      << "<text x=\"" << L + pw + 50 << "\" y=\"" << ly + 4 << "\">" << order[i] << "</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

}  // namespace cagemark
