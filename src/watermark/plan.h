#pragma once
/// \file plan.h
/// Choosing the code, the coefficient range and the LFF strengths for one cage.
#include <Eigen/Core>

#include "watermark/options.h"

namespace cagemark {

/// Number of non-DC coefficients a payload needs: code length of one copy (rate 1/r, K, zero tail).
std::size_t coefficients_needed(std::size_t bits, int rate_inverse, int constraint_length);
/// The largest payload (at most 64 bits) whose code fits `available` coefficients at rate
/// 1/rate_inverse and constraint length K: the largest k with (k + K − 1)·rate <= available; 0 if
/// none.
std::size_t max_payload_bits(std::size_t available, int rate_inverse, int constraint_length = 3);

/// Resolves rate/K/generators and the number of copies for a cage whose basis offers
/// `available` non-null coefficients. Throws CapacityError with the vertex count needed, e.g.
/// "cage has 8 vertices; a 32-bit mark at rate 1/2 needs at least 69".
/// `num_vertices` and `null_dimension` are only for messages and T.
Plan resolve_code(const WatermarkOptions& o, std::size_t num_vertices, std::size_t null_dimension,
                  std::size_t available, bool dense_basis);

/// LFF strengths (Eq. 10): g = slope of the least-squares line through (i, s_i), i = 1..T,
/// where s_i is the amplitude spectrum (Eq. 6) of the original cage; β_i = g·i + (1 − g·T)
/// for i < T and 1 for i ≥ T. Our choice where the paper is silent: β is clamped to [1, 10] so a
/// rising spectrum never weakens low frequencies below the simple scheme, and a very steep one
/// cannot blow the distortion up.
std::vector<double> lff_beta(const Eigen::VectorXd& amplitudes, std::size_t T, std::size_t count,
                             double* gradient);

/// Fills plan.T, plan.beta, plan.lff_gradient from the original cage's coefficients
/// (rows = basis columns, normalised units).
void plan_strengths(Plan& plan, const Eigen::MatrixXd& coefficients, std::size_t num_vertices,
                    std::size_t requested_T);

/// The two marks of an invariant-layout plan, each a plan of its own: the carriers' (layout
/// Invariant, the carrier code, amplitude carrier_amplitude) and the spectral one on the fields
/// orthogonal to the invariant ones (layout Spectral, scaled by √(1 − carrier_share)).
Plan carrier_part(const Plan& plan);
Plan spectral_part(const Plan& plan);

}  // namespace cagemark
