#include "funphase/nn/graph_encoding.h"

#include <cmath>
#include <random>
#include <string>

#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::nn {
namespace {

constexpr double kEigenvalueTolerance = 1e-9;
constexpr double kNewDirectionTolerance = 1e-6;
constexpr double kSignTieTolerance = 1e-9;

torch::Tensor checked_adjacency(const torch::Tensor& adjacency) {
  if (!adjacency.defined() || adjacency.dim() != 2 || adjacency.size(0) != adjacency.size(1)) {
    throw Error("graph encoding: adjacency must be a square [J,J] tensor");
  }
  if (adjacency.size(0) == 0) throw Error("graph encoding: adjacency has no joints");
  torch::Tensor a = adjacency.detach().to(torch::kCPU, torch::kFloat64).clone();
  if (!torch::isfinite(a).all().item<bool>()) throw Error("graph encoding: adjacency is not finite");
  if ((a < 0).any().item<bool>()) throw Error("graph encoding: adjacency has negative entries");
  if (!torch::allclose(a, a.t(), 0.0, 1e-12)) throw Error("graph encoding: adjacency is not symmetric");
  a.fill_diagonal_(0.0);
  return a;
}

// Sign rule: the largest-magnitude entry becomes positive; near-ties go to the
// lowest index so that rounding noise cannot flip the choice.
void fix_sign(torch::Tensor column) {
  auto acc = column.accessor<double, 1>();
  double largest = 0.0;
  for (int64_t i = 0; i < column.size(0); ++i) largest = std::max(largest, std::abs(acc[i]));
  for (int64_t i = 0; i < column.size(0); ++i) {
    if (std::abs(acc[i]) >= largest - kSignTieTolerance) {
      if (acc[i] < 0) column.neg_();
      return;
    }
  }
}

}  // namespace

torch::Tensor normalized_laplacian(const torch::Tensor& adjacency) {
  torch::Tensor a = checked_adjacency(adjacency);
  torch::Tensor degree = a.sum(1);
  torch::Tensor inv_sqrt = torch::where(degree > 0, degree.rsqrt(), torch::zeros_like(degree));
  torch::Tensor scaled = inv_sqrt.unsqueeze(1) * a * inv_sqrt.unsqueeze(0);
  torch::Tensor laplacian = torch::eye(a.size(0), a.options()) - scaled;
  return 0.5 * (laplacian + laplacian.t());  // exactly symmetric for eigh
}

torch::Tensor canonical_eigenbasis(const torch::Tensor& values, const torch::Tensor& vectors) {
  TORCH_CHECK(values.dim() == 1 && vectors.dim() == 2 && vectors.size(0) == values.size(0) &&
                  vectors.size(1) == values.size(0),
              "canonical_eigenbasis: values [J] and vectors [J,J] expected");
  torch::Tensor v = vectors.to(torch::kCPU, torch::kFloat64).clone();
  torch::Tensor lam = values.to(torch::kCPU, torch::kFloat64);
  const int64_t n = lam.size(0);
  auto lam_acc = lam.accessor<double, 1>();
  int64_t start = 0;
  while (start < n) {
    int64_t end = start + 1;
    while (end < n && lam_acc[end] - lam_acc[end - 1] < kEigenvalueTolerance) ++end;
    const int64_t multiplicity = end - start;
    if (multiplicity > 1) {
      // The projector onto the eigenspace is independent of the basis LAPACK chose.
      torch::Tensor basis = v.slice(1, start, end);
      torch::Tensor projector = basis.matmul(basis.t());
      // Gram-Schmidt of the projector's columns, in joint order, against the
      // directions chosen so far: two passes of projections through one
      // matrix product each (classical Gram-Schmidt twice is as stable as
      // the modified form), so a star's eigenspace of a thousand directions
      // costs a few thousand tensor operations, not millions.
      torch::Tensor chosen = torch::zeros({n, multiplicity}, v.options());
      int64_t found = 0;
      for (int64_t probe = 0; probe < n && found < multiplicity; ++probe) {
        torch::Tensor candidate = projector.select(1, probe).clone();
        const double before = candidate.norm().item<double>();
        if (before < kNewDirectionTolerance) continue;
        if (found > 0) {
          torch::Tensor q = chosen.slice(1, 0, found);
          for (int pass = 0; pass < 2; ++pass) candidate -= q.matmul(q.t().matmul(candidate));
        }
        const double after = candidate.norm().item<double>();
        if (after < kNewDirectionTolerance) continue;
        chosen.select(1, found++).copy_(candidate / after);
      }
      TORCH_CHECK(found == multiplicity, "canonical_eigenbasis: could not span an eigenspace of dimension ",
                  multiplicity);
      v.slice(1, start, end).copy_(chosen);
    }
    start = end;
  }
  for (int64_t k = 0; k < n; ++k) {
    torch::Tensor column = v.select(1, k).clone();
    fix_sign(column);
    v.select(1, k).copy_(column);
  }
  return v;
}

torch::Tensor laplacian_encoding(const torch::Tensor& adjacency, int64_t count) {
  if (count < 0) throw Error("laplacian_encoding: count must be >= 0, got " + std::to_string(count));
  torch::Tensor laplacian = normalized_laplacian(adjacency);
  const int64_t joints = laplacian.size(0);
  auto [values, vectors] = torch::linalg_eigh(laplacian);
  torch::Tensor basis = canonical_eigenbasis(values, vectors);
  torch::Tensor code = torch::zeros({joints, count}, basis.options());
  const int64_t available = std::min<int64_t>(count, joints - 1);
  if (available > 0) code.slice(1, 0, available).copy_(basis.slice(1, 1, 1 + available));
  return code;
}

torch::Tensor heat_probes(int64_t rows, int64_t probes, uint64_t seed) {
  if (rows < 0 || rows > kHeatProbeJoints) {
    throw Error("heat_probes: rows must be in [0, " + std::to_string(kHeatProbeJoints) + "], got " +
                std::to_string(rows));
  }
  if (probes < 1) throw Error("heat_probes: probes must be >= 1, got " + std::to_string(probes));
  // mt19937_64's output sequence is fixed by the standard; the uniform and
  // Box-Muller steps are written out so no library-defined distribution is involved.
  std::mt19937_64 engine(seed);
  auto uniform_open = [&engine]() {  // (0, 1), 53 random bits
    return (static_cast<double>(engine() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  };
  torch::Tensor all = torch::empty({kHeatProbeJoints, probes}, torch::kFloat64);
  auto acc = all.accessor<double, 2>();
  const int64_t total = kHeatProbeJoints * probes;
  for (int64_t i = 0; i < total; i += 2) {
    const double radius = std::sqrt(-2.0 * std::log(uniform_open()));
    const double angle = 2.0 * M_PI * uniform_open();
    acc[i / probes][i % probes] = radius * std::cos(angle);
    if (i + 1 < total) acc[(i + 1) / probes][(i + 1) % probes] = radius * std::sin(angle);
  }
  return all.slice(0, 0, rows).clone();
}

torch::Tensor heat_diffusion_encoding(const torch::Tensor& adjacency, const std::vector<double>& times,
                                      int64_t probes, uint64_t seed) {
  torch::Tensor laplacian = normalized_laplacian(adjacency);
  const int64_t joints = laplacian.size(0);
  if (joints > kHeatProbeJoints) {
    throw Error("heat_diffusion_encoding: " + std::to_string(joints) + " joints exceed the probe limit " +
                std::to_string(kHeatProbeJoints));
  }
  for (double t : times) {
    if (!(t >= 0.0) || !std::isfinite(t)) {
      throw Error("heat_diffusion_encoding: diffusion times must be finite and >= 0, got " + std::to_string(t));
    }
  }
  torch::Tensor r = heat_probes(joints, probes, seed);
  // e^{-tL} = V diag(e^{-t lambda}) V^T does not depend on the basis chosen
  // inside repeated eigenspaces, so no canonicalisation is needed here.
  auto [values, vectors] = torch::linalg_eigh(laplacian);
  torch::Tensor projected = vectors.t().matmul(r);  // [J,Q]
  std::vector<torch::Tensor> blocks;
  blocks.reserve(times.size());
  for (double t : times) {
    torch::Tensor decay = torch::exp(-t * values).unsqueeze(1);
    blocks.push_back(vectors.matmul(decay * projected));
  }
  if (blocks.empty()) return torch::zeros({joints, 0}, torch::kFloat64);
  return torch::cat(blocks, 1);
}

}  // namespace funphase::nn
