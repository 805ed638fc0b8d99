// Fresh .usda layers from cages (format changes and `cagemark convert`): the minimal valid layer
// of asset-conventions §2.3, one `def Mesh` per cage, every SubdivTags field spelled out so that
// no USD fallback has to be guessed by the reader.
#include <cctype>
#include <cmath>
#include <limits>
#include <set>

#include "core/error.h"
#include "formats/usd/usda.h"
#include "formats/usd/usda_lexer.h"
#include "mesh/mesh.h"

namespace cagemark {

namespace {

constexpr int kPerLine = 12;  // list elements per line, to keep the layer readable in an editor
constexpr const char* kIndent = "        ";

/// A valid, unique USD identifier from a cage name.
std::string prim_name(const std::string& name, std::set<std::string>& used) {
  std::string s;
  for (char c : name) {
    const auto u = static_cast<unsigned char>(c);
    s += (std::isalnum(u) || c == '_') ? c : '_';
  }
  if (s.empty()) s = "Cage";
  if (std::isdigit(static_cast<unsigned char>(s[0]))) s = "_" + s;
  std::string unique = s;
  for (int k = 2; used.count(unique); ++k) unique = s + "_" + std::to_string(k);
  used.insert(unique);
  return unique;
}

template <class T, class Put>
void put_list(std::string& out, const char* decl, const std::vector<T>& values, Put put) {
  out += kIndent;
  out += decl;
  out += " = [";
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) out += (i % kPerLine == 0) ? std::string(",\n") + kIndent + "    " : std::string(", ");
    put(out, values[i]);
  }
  out += "]\n";
}

void put_int(std::string& out, std::uint32_t v) { out += std::to_string(v); }
void put_float(std::string& out, double v) { usd::append_number(out, static_cast<float>(v), true); }

void put_point(std::string& out, const Eigen::Vector3d& p) {
  out += '(';
  for (int k = 0; k < 3; ++k) {
    if (k) out += ", ";
    put_float(out, p[k]);
  }
  out += ')';
}

const char* scheme_token(const Cage& c) {
  if (!c.tags.scheme_given) {
    // The embed default for a cage whose file said nothing (pipeline/embed.cpp).
    for (auto n : c.topology.face_sizes)
      if (n != 3) return "catmullClark";
    return "loop";
  }
  switch (c.tags.scheme) {
    case Scheme::CatmullClark:
      return "catmullClark";
    case Scheme::Loop:
      return "loop";
    case Scheme::Bilinear:
      return "bilinear";
  }
  return "catmullClark";
}

const char* boundary_token(BoundaryInterpolation b) {
  switch (b) {
    case BoundaryInterpolation::None:
      return "none";
    case BoundaryInterpolation::EdgeOnly:
      return "edgeOnly";
    case BoundaryInterpolation::EdgeAndCorner:
      return "edgeAndCorner";
  }
  return "edgeAndCorner";
}

void put_mesh(std::string& out, const Cage& c, const std::string& name) {
  const char* scheme = scheme_token(c);
  out += "    def Mesh \"" + name + "\"\n    {\n";
  out += std::string(kIndent) + "uniform token subdivisionScheme = \"" + scheme + "\"\n";
  out += std::string(kIndent) + "token interpolateBoundary = \"" + boundary_token(c.tags.boundary) +
         "\"\n";
  if (std::string(scheme) == "catmullClark")
    out += std::string(kIndent) + "token triangleSubdivisionRule = \"" +
           (c.tags.smooth_triangles ? "smooth" : "catmullClark") + "\"\n";
  out += std::string(kIndent) + "uniform token orientation = \"rightHanded\"\n";
  put_list(out, "int[] faceVertexCounts", c.topology.face_sizes, put_int);
  put_list(out, "int[] faceVertexIndices", c.topology.face_vertices, put_int);
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(c.num_vertices());
  for (Eigen::Index v = 0; v < c.positions.rows(); ++v)
    pts.emplace_back(c.positions.row(v).transpose());
  put_list(out, "point3f[] points", pts, put_point);
  // extent of the stored (float) points, so it matches what USD reads.
  const Positions stored = c.positions.cast<float>().cast<double>();
  const BoundingBox box = bounding_box(stored);
  put_list(out, "float3[] extent", std::vector<Eigen::Vector3d>{box.min, box.max}, put_point);
  if (!c.tags.creases.empty()) {
    std::vector<std::uint32_t> idx, len;
    std::vector<double> sharp;
    for (const Crease& e : c.tags.creases) {
      idx.push_back(e.v0);
      idx.push_back(e.v1);
      len.push_back(2);
      sharp.push_back(e.sharpness);
    }
    put_list(out, "int[] creaseIndices", idx, put_int);
    put_list(out, "int[] creaseLengths", len, put_int);
    put_list(out, "float[] creaseSharpnesses", sharp, put_float);
  }
  if (!c.tags.corners.empty()) {
    std::vector<std::uint32_t> idx;
    std::vector<double> sharp;
    for (const Corner& k : c.tags.corners) {
      idx.push_back(k.v);
      sharp.push_back(k.sharpness);
    }
    put_list(out, "int[] cornerIndices", idx, put_int);
    put_list(out, "float[] cornerSharpnesses", sharp, put_float);
  }
  if (!c.tags.holes.empty()) put_list(out, "int[] holeIndices", c.tags.holes, put_int);
  out += "    }\n";
}

}  // namespace

std::string serialize_usda(const std::vector<Cage>& cages) {
  if (cages.empty()) throw UsageError("serialize_usda: no cage to write");
  for (const Cage& c : cages) {
    validate_polygon_cage(c);
    for (Eigen::Index v = 0; v < c.positions.rows(); ++v)
      for (int k = 0; k < 3; ++k)
        if (std::abs(c.positions(v, k)) > std::numeric_limits<float>::max())
          throw InputError("cage '" + c.name +
                           "' has a coordinate beyond the float range; USD points are point3f");
  }
  std::string out =
      "#usda 1.0\n"
      "(\n"
      "    defaultPrim = \"Cages\"\n"
      "    doc = \"Subdivision control cages written by cagemark\"\n"
      "    metersPerUnit = 1\n"
      "    upAxis = \"Y\"\n"
      ")\n\n"
      "def Xform \"Cages\"\n{\n";
  std::set<std::string> used;
  for (std::size_t i = 0; i < cages.size(); ++i) {
    if (i) out += "\n";
    put_mesh(out, cages[i], prim_name(cages[i].name, used));
  }
  out += "}\n";
  return out;
}

}  // namespace cagemark
