#include "funphase/diffusion/phase_transform.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"

namespace funphase::diffusion {
namespace fs = std::filesystem;
using nlohmann::json;

double max_frequency(int64_t latent_length) { return 0.5 * static_cast<double>(latent_length) / (2 * M_PI); }

torch::Tensor probit(const torch::Tensor& p) { return std::sqrt(2.0) * torch::erfinv(2 * p - 1); }

torch::Tensor normal_cdf(const torch::Tensor& x) { return 0.5 * (1 + torch::erf(x / std::sqrt(2.0))); }

torch::Tensor params_to_tokens(const nn::PhaseParams& p, double f_max, bool transform) {
  if (!transform) return torch::stack({p.shift, p.amplitude, p.frequency, p.offset}, -1);
  auto angle = 2 * M_PI * p.shift;
  auto u = (p.frequency / f_max).clamp(kProbitClamp, 1 - kProbitClamp);
  return torch::stack({p.amplitude * torch::cos(angle), p.amplitude * torch::sin(angle), probit(u), p.offset}, -1);
}

nn::PhaseParams tokens_to_params(const torch::Tensor& tokens, double f_max, bool transform) {
  TORCH_CHECK(tokens.dim() >= 2 && tokens.size(-1) == 4, "phase tokens must be [..., C, 4]");
  auto x0 = tokens.select(-1, 0), x1 = tokens.select(-1, 1), x2 = tokens.select(-1, 2), x3 = tokens.select(-1, 3);
  nn::PhaseParams p;
  if (!transform) {
    p.shift = x0 - torch::floor(x0 + 0.5);  // wrap to [-0.5, 0.5)
    p.amplitude = x1.clamp_min(0);
    p.frequency = x2.clamp(0, f_max);
    p.offset = x3.clone();
    return p;
  }
  p.amplitude = torch::sqrt(x0 * x0 + x1 * x1 + kAmplitudeEps * kAmplitudeEps);
  p.shift = torch::atan2(x1, x0) / (2 * M_PI);
  p.frequency = f_max * normal_cdf(x2);
  p.offset = x3.clone();
  return p;
}

torch::Tensor encoding_tokens(const nn::EncodeResult& encoded, double f_max, bool transform) {
  if (encoded.params) return params_to_tokens(*encoded.params, f_max, transform);
  return encoded.latent;
}

LatentStats LatentStats::compute(const torch::Tensor& tokens) {
  TORCH_CHECK(tokens.dim() == 3 && tokens.size(0) >= 1, "tokens must be [B, C, D] with B >= 1");
  auto t = tokens.to(torch::kFloat64);
  LatentStats s;
  auto mean = t.mean(0);
  auto std = tokens.size(0) > 1 ? t.std(0, /*unbiased=*/false) : torch::ones_like(mean);
  auto floor = 1e-6 * mean.abs().clamp_min(1.0);
  s.mean = mean.to(torch::kFloat32);
  s.std = torch::max(std, floor).to(torch::kFloat32);
  return s;
}

torch::Tensor LatentStats::standardize(const torch::Tensor& tokens) const {
  return (tokens - mean.to(tokens.device())) / std.to(tokens.device());
}

torch::Tensor LatentStats::destandardize(const torch::Tensor& z) const {
  return z * std.to(z.device()) + mean.to(z.device());
}

namespace {
json matrix_json(const torch::Tensor& m) {
  auto c = m.to(torch::kFloat64).contiguous();
  json rows = json::array();
  for (int64_t i = 0; i < c.size(0); ++i) {
    auto row = c[i];
    rows.push_back(std::vector<double>(row.data_ptr<double>(), row.data_ptr<double>() + row.numel()));
  }
  return rows;
}

torch::Tensor matrix_from_json(const json& j, const std::string& source, const char* key) {
  auto rows = j.at(key).get<std::vector<std::vector<double>>>();
  if (rows.empty() || rows.front().empty()) throw InputError(source, 0, std::string(key) + ": empty");
  const auto cols = rows.front().size();
  std::vector<double> flat;
  for (const auto& r : rows) {
    if (r.size() != cols) throw InputError(source, 0, std::string(key) + ": rows of different lengths");
    for (double x : r) {
      if (!std::isfinite(x)) throw InputError(source, 0, std::string(key) + ": non-finite value");
    }
    flat.insert(flat.end(), r.begin(), r.end());
  }
  return torch::tensor(flat, torch::kFloat64)
      .view({static_cast<int64_t>(rows.size()), static_cast<int64_t>(cols)})
      .to(torch::kFloat32);
}
}  // namespace

void save_latent_stats(const fs::path& dir, const LatentStats& stats) {
  json j{{"format", "funphase-latent-stats"}, {"mean", matrix_json(stats.mean)}, {"std", matrix_json(stats.std)}};
  write_text_atomically(dir / "latent_stats.json", j.dump(1) + "\n");
}

LatentStats load_latent_stats(const fs::path& dir) {
  const fs::path path = dir / "latent_stats.json";
  if (!fs::exists(path)) throw InputError(path.string(), 0, "latent statistics not found");
  LatentStats s;
  try {
    auto j = json::parse(read_file(path));
    if (j.value("format", "") != "funphase-latent-stats") throw InputError(path.string(), 0, "not a latent statistics file");
    s.mean = matrix_from_json(j, path.string(), "mean");
    s.std = matrix_from_json(j, path.string(), "std");
  } catch (const json::exception& e) {
    throw InputError(path.string(), 0, std::string("malformed latent statistics: ") + e.what());
  }
  if (!s.mean.sizes().equals(s.std.sizes())) throw InputError(path.string(), 0, "mean and std differ in shape");
  if ((s.std <= 0).any().item<bool>()) throw InputError(path.string(), 0, "std must be > 0");
  return s;
}

}  // namespace funphase::diffusion
