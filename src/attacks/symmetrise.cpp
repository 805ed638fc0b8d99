#include <cmath>
#include <string>

#include "attacks/attacks.h"
#include "core/error.h"

namespace cagemark {

Positions symmetrise_positions(const Topology& t, const Positions& p, double tolerance,
                               SymmetryGroup* group) {
  if (!p.allFinite()) throw InputError("symmetrise: positions contain NaN or infinite values");
  if (!(tolerance >= 0 && tolerance < 1))
    throw UsageError(
        "symmetrise: the tolerance must be in [0, 1) (a fraction of the bounding-box size), got " +
        std::to_string(tolerance));
  SymmetryOptions o;
  o.tolerance = tolerance;
  SymmetryGroup g = find_symmetry_group(t, p, o);
  // The mark blurs the pairing of near vertices; a surface of revolution's turns about its
  // principal axis are found more reliably than from anchors. The larger group is used.
  SymmetryGroup r = revolution_group(p, tolerance, o.reflections);
  if (r.order() > g.order()) g = std::move(r);
  Positions out = symmetrise(p, g);
  if (group) *group = std::move(g);
  return out;
}

}  // namespace cagemark
