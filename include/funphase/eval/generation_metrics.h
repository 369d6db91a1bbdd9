// The set-level metrics of generated motion (paper Table 2 / Table 6):
// Fréchet distance of style-classifier features (FID), style accuracy and
// diversity. docs/generation-metrics.md gives every formula. The per-motion
// physical metrics (foot sliding, coherence, ACL/ACCL) are the ones of
// eval/metrics.h, shared with the reconstruction tables.
//
// Everything is float64 on the CPU; features are [N, D] rows.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/types.h>

namespace funphase::eval {

// Mean [D] and covariance [D, D] of a feature set; the covariance is the
// unbiased one (divided by N - 1, as numpy.cov and CAMDM/MDM's evaluators).
struct FeatureStatistics {
  torch::Tensor mean;
  torch::Tensor covariance;
  int64_t count = 0;
};
// features [N, D], N >= 2; throws funphase::Error otherwise or when any value
// is not finite.
FeatureStatistics feature_statistics(const torch::Tensor& features);

// The symmetric square root of a symmetric positive semi-definite matrix
// [D, D] by eigen-decomposition: V diag(sqrt(max(λ, 0))) Vᵀ (eigenvalues that
// rounding made slightly negative count as 0).
torch::Tensor sqrtm_psd(const torch::Tensor& matrix);

// Tr((A B)^½) for symmetric PSD A and B. AB is not symmetric, but it is
// similar to A^½ B A^½, which is symmetric PSD with the same eigenvalues, so
// the trace is Σ sqrt(max(λ_i(A^½ B A^½), 0)): real by construction (the
// real part that scipy.linalg.sqrtm's complex result is reduced to).
double trace_sqrt_product(const torch::Tensor& a, const torch::Tensor& b);

// ‖μ_a − μ_b‖² + Tr(Σ_a + Σ_b − 2 (Σ_a Σ_b)^½).
double frechet_distance(const FeatureStatistics& a, const FeatureStatistics& b);

struct FidValue {
  double fid = 0.0;              // the Fréchet distance (Heusel et al. 2017)
  double fid_per_feature = 0.0;  // fid / D: CAMDM's evaluation code reports this
  int64_t count = 0, reference_count = 0;
};
// FID of features [N, D] against reference features [M, D] (N, M >= 2).
FidValue fid(const torch::Tensor& features, const torch::Tensor& reference);

// Share of rows whose argmax of logits [N, K] equals labels [N] (int64), in
// [0, 1]; NaN when N = 0.
double style_accuracy(const torch::Tensor& logits, const torch::Tensor& labels);

// Diversity of one condition: the mean distance between generated samples,
// over every unordered pair (i < j) of samples [S, T, J, 3] (style frames,
// cm: root-relative, facing-aligned, style_classifier.h):
//   (1 / P) Σ_{i<j} (1 / TJ) Σ_t Σ_k ‖x_i,k(t) − x_j,k(t)‖
// with P = S(S−1)/2. Returns {sum over pairs, pairs} so conditions pool.
std::pair<double, double> diversity_sums(const torch::Tensor& samples);
// Mean over conditions of the per-condition diversity (each condition with
// >= 2 samples counts once; NaN when none has).
double diversity(const std::vector<torch::Tensor>& samples_per_condition);

// Mean and sample standard deviation (N − 1; 0 for one value) of repeats.
struct MeanStd {
  double mean = 0.0;
  double std = 0.0;
  int64_t count = 0;
};
MeanStd mean_std(const std::vector<double>& values);

}  // namespace funphase::eval
