#pragma once
/// \file options.h
/// Watermark parameters (what the user chooses) and the plan derived from them and the cage
/// (what embed and extract both need, and what the record stores).
#include <cstddef>
#include <string>
#include <vector>

#include "ecc/convolutional.h"

namespace cagemark {

/// Coefficient modulation (paper Sec. 3.2).
enum class Modulation {
  LFF,     ///< low-frequency favouring, Eq. 9–10 (the paper's scheme)
  Simple,  ///< simple additive, Eq. 7 (Ohbuchi et al.; the baseline)
};
/// Channel code (paper Sec. 3.3).
enum class CodeKind {
  Convolutional,  ///< convolutional code + soft Viterbi (the paper's scheme)
  Repetition,     ///< message bits repeated cyclically, soft sum (the baseline)
};

/// Where the code word is placed.
enum class Layout {
  Spectral,   ///< coefficients 1..used of P, Q, R (the paper's scheme)
  Invariant,  ///< the cage's symmetry-invariant carriers (symmetry/invariant.h): averaging the
              ///< cage over its symmetry group leaves the mark intact
};
/// What the user asks for.
enum class LayoutChoice {
  Auto,  ///< Invariant when the cage's symmetry group has an axis of 3 or more turns or more
         ///< than 4 elements (a smaller group leaves a spectral mark decodable) and its carriers
         ///< hold the payload, else Spectral (with the reason in Plan::layout_note)
  Spectral,
  Invariant,  ///< CapacityError when the group leaves too few carriers; Spectral on an
              ///< asymmetric cage (every pattern is invariant there)
};
const char* layout_name(Layout l);  ///< "spectral" / "invariant"
Layout parse_layout(const std::string& s);
const char* layout_choice_name(LayoutChoice l);  ///< "auto" / "spectral" / "invariant"
LayoutChoice parse_layout_choice(const std::string& s);

const char* modulation_name(Modulation m);  ///< "lff" / "simple"
Modulation parse_modulation(const std::string& s);
const char* code_name(CodeKind c);  ///< "conv" / "repetition"
CodeKind parse_code(const std::string& s);

/// Default α: 0.005 of the bounding box's largest side, as in all of the paper's experiments.
constexpr double kDefaultAlpha = 0.005;

/// What the user chooses. Defaults are the paper's (k = 32, α = 0.005, LFF, conv) plus the two
/// extensions that `paper = true` turns off (spreading over spare coefficients and a keyed
/// message scrambler; the affine correction is a verify-side option).
struct WatermarkOptions {
  std::size_t bits = 32;         ///< payload k, 1..64
  double alpha = kDefaultAlpha;  ///< strength, in normalised units (bbox largest side = 1)
  Modulation modulation = Modulation::LFF;
  std::size_t T = 0;  ///< LFF threshold; 0 = n/10 (n = vertex count), >= 2
  CodeKind code = CodeKind::Convolutional;
  int rate_inverse = 0;  ///< 2 or 3; 0 = auto (1/3 when it fits, else 1/2)
  std::vector<std::uint32_t>
      generators;                    ///< octal generator polynomials; empty = default for the rate
  int constraint_length = 0;         ///< 0 = default for the rate (3)
  bool spread = true;                ///< repeat the interleaved code word over spare coefficients
  std::size_t max_coefficients = 0;  ///< spreading cap per axis; 0 = automatic (see plan.cpp)
  bool scramble = true;              ///< XOR the message with a keyed mask before coding
  /// Key the scrambler mask by the message too (Plan::bind_message). embed turns it on for a
  /// signed record: evidence whose message cannot be chosen after the fact. Off, the mark is
  /// bit for bit the unsigned one of every earlier version.
  bool bind_message = false;
  bool weighted_combining = true;  ///< soft values combined with weights β² (maximum-ratio)
                                   ///< instead of Eq. 19's plain mean
  /// Auto by default: a cage with an N-fold axis (N >= 3) gets the invariant layout (two
  /// marks of one message, read as one), so averaging it over its group cannot remove the mark;
  /// any other cage the spectral one, bit for bit (docs/threat-model.md).
  LayoutChoice layout = LayoutChoice::Auto;
  /// Invariant layout: share of the mark's energy on the invariant carriers; the rest is a
  /// spectral mark on the fields orthogonal to them. Symmetrisation erases the second part and
  /// leaves the first exactly; errors that are themselves symmetric (a symmetric tessellation's
  /// fit, ring-aligned quantisation) fall on the first part only. Half each: either part alone
  /// holds the mark at -3 dB; verify reads the two as one, at full strength where both survive.
  double carrier_share = 0.5;
  /// Near-symmetries defended against: per-vertex residual up to this many α (normalised units).
  /// Averaging over a near-symmetry moves vertices by about its residual, so up to ~2α it costs
  /// an attacker no more than the mark's own displacement (measured 1.5-2.5α RMS).
  double symmetry_tolerance = 2.0;
  /// Apply the paper's scheme exactly: no spreading, no scrambling, Eq. 19's plain mean.
  void set_paper() {
    spread = false;
    scramble = false;
    weighted_combining = false;
    layout = LayoutChoice::Spectral;
  }
};

/// Everything embed and extract must agree on, derived once from the options and the cage.
/// Coefficient i (1-based, the paper's index) is basis column `first_column + i - 1`.
struct Plan {
  std::size_t bits = 32;
  double alpha = kDefaultAlpha;
  Modulation modulation = Modulation::LFF;
  CodeKind code = CodeKind::Convolutional;
  ConvCode conv;                      ///< generators/K/termination (also sizes the repetition code)
  std::size_t code_length = 0;        ///< m: coded bits per copy
  std::size_t used_coefficients = 0;  ///< per axis; >= code_length; the last copy may be partial
  std::size_t first_column = 1;       ///< = the basis' null dimension (DC never modulated)
  std::size_t T = 10;
  double lff_gradient = 0;   ///< g of Eq. 10 (0 for simple modulation)
  std::vector<double> beta;  ///< β_i for i = 1..used(); all 1 for simple modulation
  bool scramble = true;
  bool weighted_combining = true;
  std::string salt;  ///< hex; per-cage input to the keyed interleavers/scrambler
  Layout layout = Layout::Spectral;
  /// Invariant layout: the group (order, symmetry/group.h digest) found on the original with
  /// per-vertex tolerance symmetry_tolerance (fraction of the bbox side), its carriers and their
  /// common amplitude (normalised units; the spectral plan's energy shared among the carriers).
  std::size_t symmetry_order = 1;
  std::string symmetry_digest;
  double symmetry_tolerance = 0;
  std::size_t carriers = 0;
  double carrier_amplitude = 0;
  /// Invariant layout: the carriers' own code (the fields above, code..code_length, are the
  /// spectral part's) and their share of the energy (the spectral part has the rest).
  CodeKind carrier_code = CodeKind::Convolutional;
  ConvCode carrier_conv;
  std::size_t carrier_code_length = 0;
  double carrier_share = 0;
  std::string layout_note;  ///< why Auto chose what it chose (reports only, not recorded)
  /// The scrambler mask is keyed by the message too (signed records, format 2): a record's
  /// message can then not be chosen after the fact to match what a suspect decodes to
  /// (docs/threat-model.md).
  bool bind_message = false;
  std::size_t used() const { return used_coefficients; }
  /// Number of (possibly partial) copies of the code word: per axis (spectral) or over the
  /// carriers (a carrier part, see carrier_part()).
  std::size_t copies() const {
    const std::size_t slots = layout == Layout::Invariant ? carriers : used_coefficients;
    return (slots + code_length - 1) / code_length;
  }
  int rate_inverse() const { return static_cast<int>(conv.generators.size()); }
};

}  // namespace cagemark
