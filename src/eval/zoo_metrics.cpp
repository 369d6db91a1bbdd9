#include "funphase/eval/zoo_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/core/text.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace funphase::eval {
namespace {

// Pairs of windows compared at once: A·B·W·J doubles per coordinate's
// differences, about 20 MB at this block size for a 40-joint, 15-frame window.
constexpr int64_t kBlockPairs = 4096;

// Positions [T, J, 3] moved so frame 0's root is on the ground origin and
// turned about +Y so `forward` (frame 0's facing, [3] on the ground) is +Z.
torch::Tensor canonical(const torch::Tensor& positions, const torch::Tensor& forward) {
  auto opts = positions.options();
  auto first = positions[0];
  const double yaw = data::facing_yaw(forward).item<double>();
  auto origin = torch::stack({first[0][0], torch::zeros({}, opts), first[0][2]});
  // R_y(-yaw): takes the facing (sin yaw, 0, cos yaw) to +Z. Rows are points, so multiply by its transpose.
  const double c = std::cos(yaw), s = std::sin(yaw);
  auto turn = torch::tensor({{c, 0.0, -s}, {0.0, 1.0, 0.0}, {s, 0.0, c}}, opts);
  return torch::matmul(positions - origin, turn.transpose(0, 1));
}

// Windows [N, W, J, 3] -> [N, 3, W·J]: each coordinate a contiguous row, so
// the distance below runs on whole rows (a norm over a last axis of 3 is
// about ten times slower in LibTorch 1.13).
torch::Tensor coordinate_major(const torch::Tensor& windows) {
  return windows.to(torch::kFloat64).flatten(1, 2).permute({0, 2, 1}).contiguous();
}

// a [A, 3, K], b [B, 3, K] -> [A, B]: mean over the K joints of the distance.
torch::Tensor costs_coordinate_major(const torch::Tensor& a, const torch::Tensor& b) {
  torch::Tensor squared;
  for (int64_t c = 0; c < 3; ++c) {
    auto d = a.select(1, c).unsqueeze(1) - b.select(1, c).unsqueeze(0);  // [A, B, K]
    squared = squared.defined() ? squared.addcmul_(d, d) : d * d;
  }
  return squared.sqrt_().mean(-1);
}

double finite_or_throw(double value, const char* what) {
  if (!std::isfinite(value)) throw Error(std::string("zoo metrics: ") + what + " is not finite");
  return value;
}

}  // namespace

void validate_zoo_options(const ZooMetricOptions& o) {
  if (o.window < 2) throw Error("zoo metrics: window must be >= 2 frames");
  if (o.stride < 1) throw Error("zoo metrics: stride must be >= 1");
  if (o.real_stride < 0) throw Error("zoo metrics: real stride must be >= 0 (0: the stride)");
  if (!(o.threshold > 0) || !std::isfinite(o.threshold)) throw Error("zoo metrics: threshold must be > 0");
}

double mean_bone_length(const motion::Skeleton& skeleton) {
  double sum = 0.0;
  int64_t bones = 0;
  for (int64_t j = 0; j < skeleton.num_joints(); ++j) {
    if (skeleton.parents[static_cast<size_t>(j)] < 0) continue;
    const auto& o = skeleton.offsets[static_cast<size_t>(j)];
    sum += std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
    ++bones;
  }
  if (bones == 0 || !(sum > 0)) {
    throw Error("skeleton '" + skeleton.name + "': no bone of positive length to scale by");
  }
  return sum / static_cast<double>(bones);
}

ZooMotion zoo_motion(const data::Clip& clip) {
  const auto rotations = clip.rotations.to(torch::kFloat64);
  auto fk = motion::forward_kinematics(motion::quat_to_matrix(rotations), clip.root_positions.to(torch::kFloat64),
                                       clip.skeleton);
  ZooMotion m;
  m.positions = fk.positions / mean_bone_length(clip.skeleton);
  m.facing = data::facing_directions(fk.positions, rotations.select(1, 0), data::find_facing_joints(clip.skeleton));
  return m;
}

ZooMotion zoo_motion(const torch::Tensor& positions, const data::FacingJoints& facing) {
  TORCH_CHECK(positions.dim() == 3 && positions.size(2) == 3, "zoo_motion: positions [T, J, 3] expected, got ",
              positions.sizes());
  ZooMotion m;
  m.positions = positions.to(torch::kFloat64);
  // Identity root rotations: where there is no joint pair, +Z (no turn).
  auto identity = torch::tensor({1.0, 0.0, 0.0, 0.0}, m.positions.options()).expand({positions.size(0), 4});
  m.facing = data::facing_directions(m.positions, identity, facing);
  return m;
}

torch::Tensor canonical_windows(const ZooMotion& motion, const ZooMetricOptions& options) {
  const auto& x = motion.positions;
  TORCH_CHECK(x.dim() == 3 && x.size(2) == 3 && motion.facing.dim() == 2 && motion.facing.size(0) == x.size(0),
              "canonical_windows: positions [T, J, 3] and facing [T, 3] expected, got ", x.sizes(), " and ",
              motion.facing.sizes());
  const int64_t T = x.size(0), W = options.window;
  std::vector<torch::Tensor> windows;
  for (int64_t start = 0; start + W <= T; start += options.stride) {
    windows.push_back(canonical(x.slice(0, start, start + W), motion.facing[start]));
  }
  if (windows.empty()) return torch::zeros({0, W, x.size(1), 3}, x.options());
  return torch::stack(windows);
}

torch::Tensor window_costs(const torch::Tensor& a, const torch::Tensor& b) {
  TORCH_CHECK(a.dim() == 4 && b.dim() == 4 && a.size(3) == 3 && a.sizes().slice(1) == b.sizes().slice(1),
              "window_costs: [A, W, J, 3] and [B, W, J, 3] expected, got ", a.sizes(), " and ", b.sizes());
  return costs_coordinate_major(coordinate_major(a), coordinate_major(b));
}

torch::Tensor nearest_costs(const torch::Tensor& a, const torch::Tensor& b) {
  TORCH_CHECK(b.size(0) > 0, "nearest_costs: the set to match against is empty");
  const int64_t rows = std::max<int64_t>(1, kBlockPairs / std::max<int64_t>(1, std::min<int64_t>(b.size(0), kBlockPairs)));
  const int64_t cols = std::min<int64_t>(b.size(0), kBlockPairs);
  const auto x = coordinate_major(a), y = coordinate_major(b);
  auto best = torch::full({a.size(0)}, std::numeric_limits<double>::infinity(), x.options());
  for (int64_t i = 0; i < a.size(0); i += rows) {
    auto block = x.slice(0, i, i + rows);
    auto block_best = best.slice(0, i, i + rows);
    for (int64_t j = 0; j < b.size(0); j += cols) {
      auto costs = costs_coordinate_major(block, y.slice(0, j, j + cols));
      block_best.copy_(torch::minimum(block_best, std::get<0>(costs.min(1))));
    }
  }
  return best;
}

double intra_diversity(const torch::Tensor& windows) {
  const int64_t n = windows.size(0);
  TORCH_CHECK(n >= 2, "intra_diversity: at least two windows are needed, got ", n);
  // Row blocks against every window, so a long clip's N² pairs never sit in
  // memory at once. The diagonal is 0; each unordered pair counts twice.
  const int64_t rows = std::max<int64_t>(1, kBlockPairs / n);
  const auto x = coordinate_major(windows);
  double sum = 0.0;
  for (int64_t i = 0; i < n; i += rows) {
    for (int64_t j = 0; j < n; j += kBlockPairs) {
      sum += costs_coordinate_major(x.slice(0, i, i + rows), x.slice(0, j, j + kBlockPairs)).sum().item<double>();
    }
  }
  return sum / static_cast<double>(n * (n - 1));
}

ZooScores zoo_scores(const std::vector<ZooMotion>& generated, const std::vector<ZooMotion>& real,
                     const ZooMetricOptions& options) {
  validate_zoo_options(options);
  if (generated.size() < 2) throw Error("zoo metrics: at least two generated motions are needed (inter diversity)");
  if (real.empty()) throw Error("zoo metrics: no real motion to compare with");
  const int64_t joints = generated.front().positions.size(1);
  auto windows_of = [&](const std::vector<ZooMotion>& motions, const char* side, int64_t stride, double& intra,
                        int64_t& intra_n) {
    ZooMetricOptions cut = options;
    cut.stride = stride;
    std::vector<torch::Tensor> all;
    intra = 0.0;
    intra_n = 0;
    for (const auto& m : motions) {
      if (m.positions.dim() != 3 || m.positions.size(1) != joints || m.positions.size(2) != 3) {
        throw Error(std::string("zoo metrics: a ") + side + " motion is not [T, " + std::to_string(joints) + ", 3]");
      }
      auto w = canonical_windows(m, cut);
      if (w.size(0) >= 2) {
        intra += intra_diversity(w);
        ++intra_n;
      }
      if (w.size(0) > 0) all.push_back(w);
    }
    if (all.empty()) {
      throw Error(std::string("zoo metrics: no ") + side + " motion is " + std::to_string(options.window) +
                  " frames long");
    }
    return torch::cat(all);
  };
  ZooScores s;
  int64_t intra_gen_n = 0, intra_real_n = 0;
  const auto gen = windows_of(generated, "generated", options.stride, s.intra_generated, intra_gen_n);
  const auto ref = windows_of(real, "real", options.real_stride > 0 ? options.real_stride : options.stride,
                              s.intra_real, intra_real_n);
  s.intra_generated = intra_gen_n ? s.intra_generated / intra_gen_n : std::numeric_limits<double>::quiet_NaN();
  s.intra_real = intra_real_n ? s.intra_real / intra_real_n : std::numeric_limits<double>::quiet_NaN();
  s.intra_diversity_diff = std::abs(s.intra_generated - s.intra_real);
  s.generated_motions = static_cast<int64_t>(generated.size());
  s.real_motions = static_cast<int64_t>(real.size());
  s.generated_windows = gen.size(0);
  s.real_windows = ref.size(0);
  s.local_diversity = finite_or_throw(nearest_costs(gen, ref).mean().item<double>(), "local diversity");
  const auto covered = nearest_costs(ref, gen);
  s.coverage = (covered < options.threshold).to(torch::kFloat64).mean().item<double>();
  s.median_match = covered.median().item<double>();
  // Inter diversity: whole generated motions, each in its own canonical frame,
  // over the frames every one of them has.
  int64_t frames = generated.front().positions.size(0);
  for (const auto& m : generated) frames = std::min<int64_t>(frames, m.positions.size(0));
  std::vector<torch::Tensor> whole;
  for (const auto& m : generated) whole.push_back(canonical(m.positions.slice(0, 0, frames), m.facing[0]));
  auto [sum, pairs] = diversity_sums(torch::stack(whole));
  s.inter_diversity = finite_or_throw(sum / pairs, "inter diversity");
  return s;
}

ZooSummary zoo_summary(std::vector<ZooScores> characters) {
  ZooSummary out;
  std::vector<double> cov, local, inter, intra;
  // A character without two windows in one motion has no intra diversity
  // (NaN): it is left out of that mean only.
  for (const auto& c : characters) {
    cov.push_back(c.coverage);
    local.push_back(c.local_diversity);
    inter.push_back(c.inter_diversity);
    if (std::isfinite(c.intra_diversity_diff)) intra.push_back(c.intra_diversity_diff);
  }
  out.coverage = mean_std(cov);
  out.local_diversity = mean_std(local);
  out.inter_diversity = mean_std(inter);
  out.intra_diversity_diff = mean_std(intra);
  out.characters = std::move(characters);
  return out;
}

std::string zoo_markdown(const ZooSummary& summary, const std::string& label, const ZooMetricOptions& options) {
  auto pm = [](const MeanStd& m, double scale, int digits) {
    return format_text("%.*f ± %.*f", digits, m.mean * scale, digits, m.std * scale);
  };
  std::string md = format_text(
      "Table 3 (AnyTop's protocol): %lld-frame windows, stride %lld (real: %lld), coverage below %.3f mean bone "
      "lengths; mean ± std over %zu characters.\n\n",
      static_cast<long long>(options.window), static_cast<long long>(options.stride),
      static_cast<long long>(options.real_stride > 0 ? options.real_stride : options.stride), options.threshold,
      summary.characters.size());
  md += "| method | Cov. % ↑ | Div. (Local) ↑ | Div. (Inter) ↑ | Intra Div. Diff. ↓ |\n|---|---:|---:|---:|---:|\n";
  md += "| " + label + " | " + pm(summary.coverage, 100.0, 0) + " | " + pm(summary.local_diversity, 1.0, 2) + " | " +
        pm(summary.inter_diversity, 1.0, 2) + " | " + pm(summary.intra_diversity_diff, 1.0, 2) + " |\n\n";
  md += "| character | generated (windows) | real (windows) | Cov. % | median match | Local | Inter | Intra gen. | "
        "Intra real | Diff. |\n";
  md += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& c : summary.characters) {
    md += format_text("| %s | %lld (%lld) | %lld (%lld) | %.1f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f |\n",
                      c.character.c_str(), static_cast<long long>(c.generated_motions),
                      static_cast<long long>(c.generated_windows), static_cast<long long>(c.real_motions),
                      static_cast<long long>(c.real_windows), 100.0 * c.coverage, c.median_match, c.local_diversity,
                      c.inter_diversity, c.intra_generated, c.intra_real, c.intra_diversity_diff);
  }
  return md;
}

nlohmann::json zoo_json(const ZooSummary& summary, const ZooMetricOptions& options) {
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  auto ms = [&](const MeanStd& m) { return nlohmann::json{{"mean", number(m.mean)}, {"std", number(m.std)}}; };
  nlohmann::json characters = nlohmann::json::array();
  for (const auto& c : summary.characters) {
    characters.push_back({{"character", c.character},
                          {"coverage", number(c.coverage)},
                          {"median_match", number(c.median_match)},
                          {"local_diversity", number(c.local_diversity)},
                          {"inter_diversity", number(c.inter_diversity)},
                          {"intra_generated", number(c.intra_generated)},
                          {"intra_real", number(c.intra_real)},
                          {"intra_diversity_diff", number(c.intra_diversity_diff)},
                          {"generated_motions", c.generated_motions},
                          {"real_motions", c.real_motions},
                          {"generated_windows", c.generated_windows},
                          {"real_windows", c.real_windows}});
  }
  return {{"format", "funphase-zoo-metrics"},
          {"window", options.window},
          {"stride", options.stride},
          {"real_stride", options.real_stride > 0 ? options.real_stride : options.stride},
          {"threshold_mean_bones", options.threshold},
          {"coverage", ms(summary.coverage)},
          {"local_diversity", ms(summary.local_diversity)},
          {"inter_diversity", ms(summary.inter_diversity)},
          {"intra_diversity_diff", ms(summary.intra_diversity_diff)},
          {"characters", characters}};
}

}  // namespace funphase::eval
