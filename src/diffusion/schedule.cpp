#include "funphase/diffusion/schedule.h"

#include <algorithm>
#include <cmath>

#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::diffusion {

NoiseSchedule::NoiseSchedule(int64_t timesteps, double beta_min, double beta_max) : T_(timesteps) {
  if (timesteps < 1) throw Error("diffusion timesteps must be >= 1, got " + std::to_string(timesteps));
  if (!(beta_min > 0 && beta_min <= beta_max && beta_max < 1)) {
    throw Error("diffusion betas must satisfy 0 < beta_min <= beta_max < 1");
  }
  beta_.assign(static_cast<size_t>(T_ + 1), 0.0);
  alpha_bar_.assign(static_cast<size_t>(T_ + 1), 1.0);
  for (int64_t t = 1; t <= T_; ++t) {
    beta_[t] = beta_min + (static_cast<double>(t) / static_cast<double>(T_)) * (beta_max - beta_min);
    alpha_bar_[t] = alpha_bar_[t - 1] * (1.0 - beta_[t]);
  }
  alpha_bar_tensor_ = torch::tensor(alpha_bar_, torch::kFloat64).to(torch::kFloat32);
}

double NoiseSchedule::beta(int64_t t) const {
  if (t < 1 || t > T_) throw Error("timestep " + std::to_string(t) + " outside 1.." + std::to_string(T_));
  return beta_[static_cast<size_t>(t)];
}

double NoiseSchedule::alpha_bar(int64_t t) const {
  if (t < 0 || t > T_) throw Error("timestep " + std::to_string(t) + " outside 0.." + std::to_string(T_));
  return alpha_bar_[static_cast<size_t>(t)];
}

torch::Tensor NoiseSchedule::alpha_bar(const torch::Tensor& t) const {
  return alpha_bar_tensor_.index_select(0, t.to(torch::kCPU, torch::kInt64)).to(t.device());
}

torch::Tensor q_sample(const torch::Tensor& z0, const torch::Tensor& eps, const torch::Tensor& ab) {
  return torch::sqrt(ab) * z0 + torch::sqrt(1 - ab) * eps;
}

torch::Tensor v_target(const torch::Tensor& z0, const torch::Tensor& eps, const torch::Tensor& ab) {
  return torch::sqrt(ab) * eps - torch::sqrt(1 - ab) * z0;
}

torch::Tensor x0_from_v(const torch::Tensor& zt, const torch::Tensor& v, const torch::Tensor& ab) {
  return torch::sqrt(ab) * zt - torch::sqrt(1 - ab) * v;
}

torch::Tensor eps_from_v(const torch::Tensor& zt, const torch::Tensor& v, const torch::Tensor& ab) {
  return torch::sqrt(ab) * v + torch::sqrt(1 - ab) * zt;
}

torch::Tensor min_snr_v_weight(const torch::Tensor& ab, double gamma) {
  auto snr = ab / (1 - ab);
  return torch::clamp_max(snr, gamma) / (snr + 1);
}

std::vector<int64_t> ddim_timesteps(int64_t timesteps, int64_t steps) {
  if (steps < 1 || steps > timesteps) {
    throw Error("DDIM steps must be in 1.." + std::to_string(timesteps) + ", got " + std::to_string(steps));
  }
  std::vector<int64_t> ts;
  for (int64_t s = 0; s <= steps; ++s) ts.push_back(s * timesteps / steps);
  return ts;
}

torch::Tensor randn(std::mt19937_64& rng, torch::IntArrayRef shape) {
  auto out = torch::empty(shape, torch::kFloat32);
  const int64_t n = out.numel();
  float* p = out.data_ptr<float>();
  constexpr double kScale = 1.0 / 9007199254740992.0;  // 2^-53
  for (int64_t i = 0; i < n; i += 2) {
    const double u1 = 1.0 - static_cast<double>(rng() >> 11) * kScale;  // (0, 1]
    const double u2 = static_cast<double>(rng() >> 11) * kScale;
    const double r = std::sqrt(-2.0 * std::log(u1));
    p[i] = static_cast<float>(r * std::cos(2 * M_PI * u2));
    if (i + 1 < n) p[i + 1] = static_cast<float>(r * std::sin(2 * M_PI * u2));
  }
  return out;
}

torch::Tensor ddim_sample(const NoiseSchedule& schedule, const VelocityFn& velocity, const torch::Tensor& noise,
                          int64_t steps, double eta, std::mt19937_64& rng,
                          const std::function<void(int64_t, int64_t)>& on_step) {
  if (!(eta >= 0)) throw Error("DDIM eta must be >= 0");
  const auto ts = ddim_timesteps(schedule.timesteps(), steps);
  torch::Tensor z = noise;
  for (int64_t s = steps; s >= 1; --s) {
    const int64_t t = ts[static_cast<size_t>(s)], prev = ts[static_cast<size_t>(s - 1)];
    const double ab = schedule.alpha_bar(t), abp = schedule.alpha_bar(prev);
    auto v = velocity(z, t);
    auto x0 = std::sqrt(ab) * z - std::sqrt(1 - ab) * v;
    auto eps = std::sqrt(ab) * v + std::sqrt(1 - ab) * z;
    const double sigma = eta * std::sqrt((1 - abp) / (1 - ab)) * std::sqrt(std::max(0.0, 1 - ab / abp));
    const double keep = std::sqrt(std::max(0.0, 1 - abp - sigma * sigma));
    z = std::sqrt(abp) * x0 + keep * eps;
    if (sigma > 0) z = z + sigma * randn(rng, z.sizes()).to(z.device());
    if (on_step) on_step(steps - s + 1, steps);
  }
  return z;
}

}  // namespace funphase::diffusion
