#include "watermark/plan.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace cagemark {

const char* layout_name(Layout l) { return l == Layout::Invariant ? "invariant" : "spectral"; }
Layout parse_layout(const std::string& s) {
  if (s == "spectral") return Layout::Spectral;
  if (s == "invariant") return Layout::Invariant;
  throw UsageError("unknown layout '" + s + "' (expected spectral or invariant)");
}
const char* layout_choice_name(LayoutChoice l) {
  return l == LayoutChoice::Auto ? "auto" : l == LayoutChoice::Invariant ? "invariant" : "spectral";
}
LayoutChoice parse_layout_choice(const std::string& s) {
  if (s == "auto") return LayoutChoice::Auto;
  if (s == "spectral") return LayoutChoice::Spectral;
  if (s == "invariant" || s == "symmetric") return LayoutChoice::Invariant;
  throw UsageError("unknown --layout '" + s + "' (expected auto, spectral or invariant)");
}

const char* modulation_name(Modulation m) { return m == Modulation::LFF ? "lff" : "simple"; }
Modulation parse_modulation(const std::string& s) {
  if (s == "lff") return Modulation::LFF;
  if (s == "simple") return Modulation::Simple;
  throw UsageError("unknown modulation '" + s + "' (expected lff or simple)");
}
const char* code_name(CodeKind c) { return c == CodeKind::Convolutional ? "conv" : "repetition"; }
CodeKind parse_code(const std::string& s) {
  if (s == "conv" || s == "convolutional") return CodeKind::Convolutional;
  if (s == "repetition" || s == "rep") return CodeKind::Repetition;
  throw UsageError("unknown code '" + s + "' (expected conv or repetition)");
}

std::size_t coefficients_needed(std::size_t bits, int rate_inverse, int constraint_length) {
  return (bits + static_cast<std::size_t>(constraint_length - 1)) *
         static_cast<std::size_t>(rate_inverse);
}

std::size_t max_payload_bits(std::size_t available, int rate_inverse, int constraint_length) {
  const auto r = static_cast<std::size_t>(rate_inverse);
  const auto tail = static_cast<std::size_t>(constraint_length - 1);
  if (available / r <= tail) return 0;
  return std::min<std::size_t>(64, available / r - tail);
}

namespace {

ConvCode code_for(const WatermarkOptions& o, int rate_inverse) {
  ConvCode c = default_code(rate_inverse);
  if (o.constraint_length > 0 && o.constraint_length != c.constraint_length) {
    c.constraint_length = o.constraint_length;
    if (o.generators.empty()) {
      // Standard maximum-free-distance codes for K = 7 (the NASA/CCSDS pair and its rate-1/3
      // extension); other K need explicit generators.
      if (o.constraint_length == 7)
        c.generators = rate_inverse == 2 ? std::vector<std::uint32_t>{0171, 0133}
                                         : std::vector<std::uint32_t>{0133, 0171, 0165};
      else
        throw UsageError("constraint length " + std::to_string(o.constraint_length) +
                         " needs --generators (defaults exist for K = 3 and K = 7)");
    }
  }
  if (!o.generators.empty()) c.generators = o.generators;
  c.terminate = true;
  validate(c);
  return c;
}

std::string rate_text(int r) { return "1/" + std::to_string(r); }

}  // namespace

Plan resolve_code(const WatermarkOptions& o, std::size_t num_vertices, std::size_t null_dimension,
                  std::size_t available, bool dense_basis) {
  if (o.bits < 1 || o.bits > 64)
    throw UsageError("payload must be 1..64 bits, got " + std::to_string(o.bits));
  if (!(o.alpha >= 0) || !std::isfinite(o.alpha))
    throw UsageError("strength must be a finite number >= 0");
  Plan plan;
  plan.bits = o.bits;
  plan.alpha = o.alpha;
  plan.modulation = o.modulation;
  plan.code = o.code;
  plan.scramble = o.scramble;
  plan.bind_message = o.scramble && o.bind_message;
  plan.weighted_combining = o.weighted_combining;
  plan.first_column = null_dimension;

  int rate = o.rate_inverse;
  if (!o.generators.empty()) {
    if (rate != 0 && rate != static_cast<int>(o.generators.size()))
      throw UsageError("--rate 1/" + std::to_string(rate) + " contradicts " +
                       std::to_string(o.generators.size()) + " generators");
    rate = static_cast<int>(o.generators.size());
  }
  if (rate == 0) {
    // The paper used rate 1/3 where the cage allowed it (154 and 200 vertices) and 1/2 for the
    // 86-vertex SubFandisk: take the strongest code that fits.
    ConvCode c3 = code_for(o, 3);
    rate = coefficients_needed(o.bits, 3, c3.constraint_length) <= available ? 3 : 2;
  }
  plan.conv = code_for(o, rate);
  plan.code_length = coded_length(plan.conv, o.bits);
  if (plan.code_length > available) {
    std::size_t need = plan.code_length + std::max<std::size_t>(null_dimension, 1);
    throw CapacityError(
        "cage has " + std::to_string(num_vertices) + " vertices; a " + std::to_string(o.bits) +
        "-bit mark at rate " + rate_text(rate) + " needs at least " + std::to_string(need) +
        (rate == 3 ? " (try --rate 1/2)" : "") + (o.bits > 8 ? " (or fewer --bits)" : ""));
  }
  std::size_t cap = plan.code_length;
  if (o.spread) {
    if (o.max_coefficients > 0)
      cap = std::max(plan.code_length, std::min(o.max_coefficients, available));
    else
      // Dense bases have every coefficient for free: use them all. Partial (sparse) bases cost
      // time per extra eigenpair (Lanczos orthogonalisation grows with their number), so cages
      // up to 2000 vertices get two copies and larger ones one (keeps a 10k-vertex embed within
      // its 2 s budget; such cages are robust with the paper's single copy anyway).
      cap = dense_basis ? available
                        : std::min(available, (num_vertices <= 2000 ? 2 : 1) * plan.code_length);
  }
  plan.used_coefficients = cap;
  return plan;
}

std::vector<double> lff_beta(const Eigen::VectorXd& s, std::size_t T, std::size_t count,
                             double* gradient) {
  // Least-squares line through (i, s_i), i = 1..T (1-based, s(0) is coefficient 1).
  const std::size_t t = std::min<std::size_t>(T, static_cast<std::size_t>(s.size()));
  double g = 0;
  if (t >= 2) {
    double mi = 0, ms = 0;
    for (std::size_t i = 1; i <= t; ++i) {
      mi += static_cast<double>(i);
      ms += s(static_cast<Eigen::Index>(i - 1));
    }
    mi /= static_cast<double>(t);
    ms /= static_cast<double>(t);
    double sxy = 0, sxx = 0;
    for (std::size_t i = 1; i <= t; ++i) {
      double dx = static_cast<double>(i) - mi;
      sxy += dx * (s(static_cast<Eigen::Index>(i - 1)) - ms);
      sxx += dx * dx;
    }
    g = sxx > 0 ? sxy / sxx : 0;
  }
  if (gradient) *gradient = g;
  std::vector<double> beta(count, 1.0);
  for (std::size_t i = 1; i <= count && i < T; ++i)
    beta[i - 1] =
        std::clamp(g * static_cast<double>(i) + (1.0 - g * static_cast<double>(T)), 1.0, 10.0);
  return beta;
}

void plan_strengths(Plan& plan, const Eigen::MatrixXd& coefficients, std::size_t num_vertices,
                    std::size_t requested_T) {
  const std::size_t used = plan.used();
  // T defaults to n/10 (the paper); it cannot exceed the coefficients we have a spectrum for.
  std::size_t T = requested_T > 0 ? requested_T : std::max<std::size_t>(2, num_vertices / 10);
  const std::size_t have = static_cast<std::size_t>(coefficients.rows()) - plan.first_column;
  T = std::min(T, have);
  plan.T = T;
  if (plan.modulation == Modulation::Simple) {
    plan.beta.assign(used, 1.0);
    plan.lff_gradient = 0;
    return;
  }
  Eigen::VectorXd amp(static_cast<Eigen::Index>(have));
  for (std::size_t i = 0; i < have; ++i)
    amp(static_cast<Eigen::Index>(i)) =
        coefficients.row(static_cast<Eigen::Index>(plan.first_column + i)).norm();  // Eq. 6
  plan.beta = lff_beta(amp, T, used, &plan.lff_gradient);
}

Plan carrier_part(const Plan& plan) {
  Plan p = plan;
  p.code = plan.carrier_code;
  p.conv = plan.carrier_conv;
  p.code_length = plan.carrier_code_length;
  return p;
}

Plan spectral_part(const Plan& plan) {
  Plan p = plan;
  p.layout = Layout::Spectral;
  return p;
}

}  // namespace cagemark
