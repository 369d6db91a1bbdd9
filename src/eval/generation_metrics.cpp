#include "funphase/eval/generation_metrics.h"

#include <cmath>
#include <limits>
#include <string>

#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::eval {

FeatureStatistics feature_statistics(const torch::Tensor& features) {
  if (features.dim() != 2 || features.size(0) < 2) {
    throw Error("feature statistics: need [N, D] features with N >= 2, got " +
                std::to_string(features.dim() == 2 ? features.size(0) : -1) + " rows");
  }
  torch::Tensor x = features.to(torch::kCPU, torch::kFloat64);
  if (!torch::isfinite(x).all().item<bool>()) throw Error("feature statistics: features hold NaN or infinity");
  FeatureStatistics s;
  s.count = x.size(0);
  s.mean = x.mean(0);
  torch::Tensor centred = x - s.mean;
  s.covariance = centred.t().mm(centred) / static_cast<double>(s.count - 1);
  return s;
}

torch::Tensor sqrtm_psd(const torch::Tensor& matrix) {
  TORCH_CHECK(matrix.dim() == 2 && matrix.size(0) == matrix.size(1), "sqrtm_psd: square matrix expected");
  torch::Tensor m = matrix.to(torch::kFloat64);
  m = 0.5 * (m + m.t());  // exact symmetry for eigh
  auto [values, vectors] = torch::linalg_eigh(m, "L");
  return vectors.mm(torch::diag(values.clamp_min(0).sqrt())).mm(vectors.t());
}

double trace_sqrt_product(const torch::Tensor& a, const torch::Tensor& b) {
  torch::Tensor root = sqrtm_psd(a);
  torch::Tensor inner = root.mm(b.to(torch::kFloat64)).mm(root);
  inner = 0.5 * (inner + inner.t());
  torch::Tensor values = std::get<0>(torch::linalg_eigh(inner, "L"));
  return values.clamp_min(0).sqrt().sum().item<double>();
}

double frechet_distance(const FeatureStatistics& a, const FeatureStatistics& b) {
  TORCH_CHECK(a.mean.numel() == b.mean.numel(), "frechet_distance: feature sizes differ");
  const double mean_term = (a.mean - b.mean).pow(2).sum().item<double>();
  const double traces = a.covariance.trace().item<double>() + b.covariance.trace().item<double>();
  return mean_term + traces - 2.0 * trace_sqrt_product(a.covariance, b.covariance);
}

FidValue fid(const torch::Tensor& features, const torch::Tensor& reference) {
  if (features.dim() != 2 || reference.dim() != 2 || features.size(1) != reference.size(1)) {
    throw Error("FID: features and reference must be [N, D] with the same D");
  }
  FidValue v;
  v.fid = frechet_distance(feature_statistics(features), feature_statistics(reference));
  v.fid_per_feature = v.fid / static_cast<double>(features.size(1));
  v.count = features.size(0);
  v.reference_count = reference.size(0);
  return v;
}

double style_accuracy(const torch::Tensor& logits, const torch::Tensor& labels) {
  TORCH_CHECK(logits.dim() == 2 && labels.dim() == 1 && logits.size(0) == labels.size(0),
              "style_accuracy: logits [N, K] and labels [N] expected");
  if (logits.size(0) == 0) return std::numeric_limits<double>::quiet_NaN();
  return logits.argmax(1).eq(labels.to(torch::kInt64)).to(torch::kFloat64).mean().item<double>();
}

std::pair<double, double> diversity_sums(const torch::Tensor& samples) {
  TORCH_CHECK(samples.dim() == 4 && samples.size(3) == 3, "diversity: samples [S, T, J, 3] expected, got ",
              samples.sizes());
  const int64_t s = samples.size(0);
  if (s < 2) return {0.0, 0.0};
  torch::Tensor x = samples.to(torch::kFloat64).flatten(1, 2);  // [S, TJ, 3]
  double sum = 0.0;
  for (int64_t i = 0; i + 1 < s; ++i) {
    // Distances of sample i to every later sample, mean over frames and joints.
    torch::Tensor d = (x.slice(0, i + 1) - x[i]).norm(2, -1).mean(1);
    sum += d.sum().item<double>();
  }
  return {sum, static_cast<double>(s * (s - 1) / 2)};
}

double diversity(const std::vector<torch::Tensor>& samples_per_condition) {
  double total = 0.0;
  int64_t conditions = 0;
  for (const auto& samples : samples_per_condition) {
    auto [sum, pairs] = diversity_sums(samples);
    if (pairs <= 0) continue;
    total += sum / pairs;
    ++conditions;
  }
  return conditions ? total / conditions : std::numeric_limits<double>::quiet_NaN();
}

MeanStd mean_std(const std::vector<double>& values) {
  MeanStd m;
  m.count = static_cast<int64_t>(values.size());
  if (values.empty()) {
    m.mean = m.std = std::numeric_limits<double>::quiet_NaN();
    return m;
  }
  for (double v : values) m.mean += v;
  m.mean /= m.count;
  if (m.count > 1) {
    double ss = 0.0;
    for (double v : values) ss += (v - m.mean) * (v - m.mean);
    m.std = std::sqrt(ss / (m.count - 1));
  }
  return m;
}

}  // namespace funphase::eval
