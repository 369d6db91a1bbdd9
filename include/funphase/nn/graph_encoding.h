// Positional codes for the joints of a skeleton graph (paper supp. 7.1 (ii)).
//
// Both encodings take the skeleton as a symmetric, non-negative adjacency
// tensor [J,J] (any dtype; nonzero = edge, the diagonal is ignored) and are
// computed in float64 on the CPU. They are pure functions of the graph (and
// seed): the same skeleton gives the same codes on every machine up to float64
// rounding (about 1e-14; no sign flips or eigenspace rotations), which a
// checkpoint relies on to decode the joints it was trained with.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/types.h>

namespace funphase::nn {

// Normalised Laplacian L = I - D^-1/2 A D^-1/2 [J,J] float64. An isolated
// joint (degree 0) gets L_jj = 1 and no off-diagonal entries.
// Throws funphase::Error when `adjacency` is not square, not finite,
// negative or not symmetric.
torch::Tensor normalized_laplacian(const torch::Tensor& adjacency);

// The first `count` non-trivial eigenvectors of the normalised Laplacian as
// columns, [J,count] float64, ordered by ascending eigenvalue. The first
// eigenvector (eigenvalue 0, proportional to D^1/2 1 for a connected graph) is
// dropped; columns beyond J-1 are zero. Made canonical by
// canonical_eigenbasis() below, so equivalent constructions of the same
// skeleton (edge order, dtype, scaling of A) give the same code.
torch::Tensor laplacian_encoding(const torch::Tensor& adjacency, int64_t count);

// Makes an eigen-decomposition canonical. `values` [J] ascending, `vectors`
// [J,J] orthonormal columns (float64). Eigenvalues closer than 1e-9 form one
// eigenspace; each eigenspace of dimension > 1 is replaced by the
// Gram-Schmidt orthonormalisation, in joint-index order, of its projections of
// the standard basis vectors e_0, e_1, ... (projections that add less than
// 1e-6 of new norm are skipped). The projector does not depend on which
// rotation of the eigenspace LAPACK returned, so neither does the result. Then
// every vector's sign is fixed: its largest-magnitude entry (ties within 1e-9
// go to the lowest joint index) is made positive. Returns the new [J,J].
torch::Tensor canonical_eigenbasis(const torch::Tensor& values, const torch::Tensor& vectors);

// Heat-diffusion codes: for every time t_i and probe r^(q) ~ N(0, I), the
// diffused signal e^{-t_i L} r^(q), concatenated time-major as
// [p_t1^(1) .. p_t1^(Q), p_t2^(1) .. p_tT^(Q)] -> [J, times.size()*probes]
// float64. The probes come from a fixed, portable generator (mt19937_64 +
// Box-Muller, defined by the C++ standard, unlike std::normal_distribution)
// drawn for kHeatProbeJoints joints and truncated to J, so the seed alone
// defines them and skeletons of different sizes share the leading rows.
// Throws funphase::Error for J > kHeatProbeJoints, a negative time or
// probes < 1.
inline constexpr int64_t kHeatProbeJoints = 256;
torch::Tensor heat_diffusion_encoding(const torch::Tensor& adjacency, const std::vector<double>& times,
                                      int64_t probes, uint64_t seed);

// The probe matrix used above: [rows, probes] float64, row j identical for
// every rows > j. Exposed for tests and for reproducing codes elsewhere.
torch::Tensor heat_probes(int64_t rows, int64_t probes, uint64_t seed);

}  // namespace funphase::nn
