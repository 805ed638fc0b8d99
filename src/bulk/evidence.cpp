#include "bulk/evidence.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <sstream>

#include "core/error.h"
#include "core/text.h"
#include "mesh/mesh.h"
#include "metrics/closest_point.h"
#include "subdiv/subdivide.h"

namespace cagemark {

namespace {

std::vector<std::array<std::uint32_t, 3>> triangles_of(const Topology& t) {
  return fan_triangulate(triangulated(t));
}

std::string num(double v, const char* f = "%.1f") {
  char buf[32];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string hex_colour(const std::array<std::uint8_t, 3>& c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c[0], c[1], c[2]);
  return buf;
}

}  // namespace

DistanceField distance_field(const Cage& reference, const Positions& fitted,
                             std::size_t max_triangles) {
  if (fitted.rows() != reference.positions.rows())
    throw InputError("distance field: the fitted suspect has " + std::to_string(fitted.rows()) +
                     " vertices, the reference " + std::to_string(reference.positions.rows()));
  const std::size_t base = triangles_of(reference.topology).size();
  int level = 0;
  while (level < 2 && base << (2 * (level + 1)) <= max_triangles) ++level;
  DistanceField f;
  RefinedPositions r;
  try {
    r = refine_positions(reference, {reference.positions, fitted}, level);
  } catch (const Error&) {
    level = 0;  // a cage OpenSubdiv refuses to refine is shown as it is
    r.topology = reference.topology;
    r.positions = {reference.positions, fitted};
  }
  f.level = level;
  f.triangles = triangles_of(r.topology);
  f.positions = r.positions[1];
  const double side = std::max(bounding_box(r.positions[0]).largest_side(), 1e-300);
  const TriangleIndex index(r.positions[0], f.triangles, false);
  f.distance.resize(static_cast<std::size_t>(f.positions.rows()));
  // Vertex v of both refined surfaces is the same point of the cage's parameter domain, so a
  // triangle containing v on the reference is the natural place to start the search.
  std::vector<std::uint32_t> hint(f.distance.size(), 0);
  for (std::size_t t = 0; t < f.triangles.size(); ++t)
    for (std::uint32_t v : f.triangles[t]) hint[v] = static_cast<std::uint32_t>(t);
  for (std::size_t v = 0; v < f.distance.size(); ++v)
    f.distance[v] =
        index.closest(f.positions.row(static_cast<Eigen::Index>(v)).transpose(), hint[v]).distance /
        side;
  if (!f.distance.empty()) {
    std::vector<double> s = f.distance;
    std::sort(s.begin(), s.end());
    f.max = s.back();
    f.mean = std::accumulate(s.begin(), s.end(), 0.0) / static_cast<double>(s.size());
    f.p95 =
        s[std::min(s.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(s.size())))];
  }
  return f;
}

std::array<std::uint8_t, 3> heat_colour(double t) {
  // Nine samples of matplotlib's viridis (a published colour table), linearly interpolated.
  static const double k[9][3] = {{68, 1, 84},    {71, 44, 122},  {59, 81, 139},
                                 {44, 113, 142}, {33, 144, 141}, {39, 173, 129},
                                 {92, 200, 99},  {170, 220, 50}, {253, 231, 37}};
  if (!(t > 0)) t = 0;
  if (t > 1) t = 1;
  const double x = t * 8;
  const int i = std::min(7, static_cast<int>(x));
  const double u = x - i;
  std::array<std::uint8_t, 3> c{};
  for (int j = 0; j < 3; ++j)
    c[j] = static_cast<std::uint8_t>(std::lround(k[i][j] * (1 - u) + k[i + 1][j] * u));
  return c;
}

std::string heatmap_svg(const DistanceField& f, const std::string& title) {
  const double W = 560, H = 440, plot = 400, margin = 20;
  const Eigen::Index n = f.positions.rows();
  // View: principal axes of the surface (largest across the screen), turned 35° about the
  // vertical and tipped 20° towards the viewer, so the shape reads as 3-D.
  const Eigen::RowVector3d c =
      n ? Eigen::RowVector3d(f.positions.colwise().mean()) : Eigen::RowVector3d::Zero();
  const Eigen::MatrixXd x = f.positions.rowwise() - c;
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  if (n >= 3) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(x.transpose() * x);
    axes.col(0) = es.eigenvectors().col(2);
    axes.col(1) = es.eigenvectors().col(1);
    axes.col(2) = axes.col(0).cross(axes.col(1));
  }
  const double deg = 3.14159265358979323846 / 180, yaw = 35 * deg, pitch = 20 * deg;
  Eigen::Matrix3d ry, rx;
  ry << std::cos(yaw), 0, std::sin(yaw), 0, 1, 0, -std::sin(yaw), 0, std::cos(yaw);
  rx << 1, 0, 0, 0, std::cos(pitch), -std::sin(pitch), 0, std::sin(pitch), std::cos(pitch);
  const Eigen::MatrixXd v = x * axes * (rx * ry).transpose();  // n by 3: screen x, y, depth
  double lo_x = 1e300, hi_x = -1e300, lo_y = 1e300, hi_y = -1e300;
  for (Eigen::Index i = 0; i < n; ++i) {
    lo_x = std::min(lo_x, v(i, 0)), hi_x = std::max(hi_x, v(i, 0));
    lo_y = std::min(lo_y, v(i, 1)), hi_y = std::max(hi_y, v(i, 1));
  }
  const double span = std::max({hi_x - lo_x, hi_y - lo_y, 1e-300});
  const double scale = (plot - 2 * margin) / span;
  auto sx = [&](Eigen::Index i) {
    return margin + (v(i, 0) - lo_x) * scale + (plot - 2 * margin - (hi_x - lo_x) * scale) / 2;
  };
  auto sy = [&](Eigen::Index i) {
    return H - 20 - margin - (v(i, 1) - lo_y) * scale -
           (plot - 2 * margin - (hi_y - lo_y) * scale) / 2;
  };

  std::vector<std::size_t> order(f.triangles.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<double> depth(f.triangles.size());
  for (std::size_t t = 0; t < f.triangles.size(); ++t)
    depth[t] = v(f.triangles[t][0], 2) + v(f.triangles[t][1], 2) + v(f.triangles[t][2], 2);
  // Painter's algorithm: farthest (most negative depth, away from the viewer) first.
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return depth[a] < depth[b]; });
  const double vmax = f.p95 > 0 ? f.p95 : (f.max > 0 ? f.max : 1);

  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
    << "\" viewBox=\"0 0 " << W << " " << H << "\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n"
    << "<text x=\"10\" y=\"18\" font-family=\"sans-serif\" font-size=\"13\">" << xml_escape(title)
    << "</text>\n<g stroke-width=\"0.4\" stroke-linejoin=\"round\">\n";
  for (std::size_t t : order) {
    const auto& tri = f.triangles[t];
    const Eigen::Vector3d a = v.row(tri[0]), b = v.row(tri[1]), cc = v.row(tri[2]);
    const Eigen::Vector3d nrm = (b - a).cross(cc - a);
    const double len = nrm.norm();
    // Light from the viewer: faces seen edge-on darken a little, which shows the shape without
    // changing the colour's hue (the colour is the measurement).
    const double shade = len > 0 ? 0.7 + 0.3 * std::abs(nrm.z()) / len : 1.0;
    const double val = (f.distance[tri[0]] + f.distance[tri[1]] + f.distance[tri[2]]) / 3 / vmax;
    std::array<std::uint8_t, 3> col = heat_colour(val);
    for (auto& ch : col) ch = static_cast<std::uint8_t>(std::lround(ch * shade));
    const std::string hc = hex_colour(col);
    s << "<path d=\"M" << num(sx(tri[0])) << ' ' << num(sy(tri[0])) << 'L' << num(sx(tri[1])) << ' '
      << num(sy(tri[1])) << 'L' << num(sx(tri[2])) << ' ' << num(sy(tri[2])) << "z\" fill=\"" << hc
      << "\" stroke=\"" << hc << "\"/>\n";
  }
  s << "</g>\n";
  // Colour bar: 0 at the bottom, the scale (95th percentile) at the top.
  const double bx = plot + 40, by = 60, bh = 300, bw = 24;
  s << "<defs><linearGradient id=\"bar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">";
  for (int i = 0; i <= 8; ++i)
    s << "<stop offset=\"" << num(i / 8.0, "%.3f") << "\" stop-color=\""
      << hex_colour(heat_colour(i / 8.0)) << "\"/>";
  s << "</linearGradient></defs>\n<rect x=\"" << bx << "\" y=\"" << by << "\" width=\"" << bw
    << "\" height=\"" << bh << "\" fill=\"url(#bar)\" stroke=\"#333\"/>\n";
  for (int i = 0; i <= 4; ++i)
    s << "<text x=\"" << bx + bw + 6 << "\" y=\"" << num(by + bh - i * bh / 4 + 4)
      << "\" font-family=\"sans-serif\" font-size=\"11\">" << (i == 4 ? "&#8805; " : "")
      << num(vmax * i / 4, "%.2e") << "</text>\n";
  s << "<text x=\"" << bx - 10 << "\" y=\"" << by - 12
    << "\" font-family=\"sans-serif\" font-size=\"11\">distance / bbox</text>\n"
    << "<text x=\"10\" y=\"" << H - 8 << "\" font-family=\"sans-serif\" font-size=\"11\">level "
    << f.level << " surface, " << f.triangles.size() << " triangles; max " << num(f.max, "%.2e")
    << ", mean " << num(f.mean, "%.2e") << ", 95th percentile " << num(f.p95, "%.2e")
    << "</text>\n</svg>\n";
  return s.str();
}

}  // namespace cagemark
