// Euler angles, 6D, axis-angle and geodesic distance. Quaternions live in
// quaternion.cpp. Conventions are fixed in include/funphase/motion/rotation.h.
#include "funphase/motion/rotation.h"

#include <array>
#include <cmath>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "vector_ops.h"

namespace funphase::motion {
namespace {

using detail::matrix_from_entries;

// Axis indices (0 = X, 1 = Y, 2 = Z) of a validated order string.
std::array<int, 3> parse_order(const std::string& order) {
  validate_euler_order(order);
  std::array<int, 3> axes{};
  for (int i = 0; i < 3; ++i) axes[static_cast<size_t>(i)] = order[static_cast<size_t>(i)] - 'X';
  return axes;
}

// Rotation by `angle` [...] about one coordinate axis -> [..., 3, 3].
torch::Tensor axis_rotation(int axis, const torch::Tensor& angle) {
  torch::Tensor c = torch::cos(angle);
  torch::Tensor s = torch::sin(angle);
  torch::Tensor zero = torch::zeros_like(angle);
  torch::Tensor one = torch::ones_like(angle);
  switch (axis) {
    case 0:
      return matrix_from_entries(one, zero, zero, zero, c, -s, zero, s, c);
    case 1:
      return matrix_from_entries(c, zero, s, zero, one, zero, -s, zero, c);
    default:
      return matrix_from_entries(c, -s, zero, s, c, zero, zero, zero, one);
  }
}

void check_last_dims(const torch::Tensor& t, std::initializer_list<int64_t> tail, const char* what) {
  const int64_t n = static_cast<int64_t>(tail.size());
  bool ok = t.dim() >= n;
  int64_t i = 0;
  for (int64_t size : tail) {
    if (ok && t.size(t.dim() - n + i) != size) ok = false;
    ++i;
  }
  TORCH_CHECK(ok, what, ": unexpected shape ", t.sizes());
}

// sqrt that is exactly 0 at 0 with a zero (not NaN) gradient there.
torch::Tensor safe_sqrt(const torch::Tensor& squared) {
  torch::Tensor positive = squared > 0;
  torch::Tensor safe = torch::where(positive, squared, torch::ones_like(squared));
  return torch::where(positive, torch::sqrt(safe), torch::zeros_like(squared));
}

}  // namespace

void validate_euler_order(const std::string& order) {
  bool ok = order.size() == 3;
  for (char axis : {'X', 'Y', 'Z'}) {
    if (ok && order.find(axis) == std::string::npos) ok = false;
  }
  if (!ok) throw Error("euler order '" + order + "' is not a permutation of XYZ");
}

torch::Tensor euler_to_matrix(const torch::Tensor& angles, const std::string& order) {
  const auto axes = parse_order(order);
  check_last_dims(angles, {3}, "euler_to_matrix");
  auto parts = angles.unbind(-1);
  return torch::matmul(torch::matmul(axis_rotation(axes[0], parts[0]), axis_rotation(axes[1], parts[1])),
                       axis_rotation(axes[2], parts[2]));
}

torch::Tensor matrix_to_euler(const torch::Tensor& matrix, const std::string& order) {
  const auto axes = parse_order(order);
  check_last_dims(matrix, {3, 3}, "matrix_to_euler");
  const int64_t i = axes[0], j = axes[1], k = axes[2];
  // For R = Ri(a) Rj(b) Rk(c): R[i][k] = sign sin(b), where sign is +1 for the
  // cyclic orders (XYZ, YZX, ZXY) and -1 for the others; the remaining
  // entries of row i and column k give c and a.
  const double sign = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  auto at = [&](int64_t r, int64_t c) { return matrix.select(-2, r).select(-1, c); };
  torch::Tensor cos_b = torch::sqrt(at(i, i) * at(i, i) + at(i, j) * at(i, j));
  torch::Tensor b = torch::atan2(sign * at(i, k), cos_b);
  torch::Tensor a = torch::atan2(-sign * at(j, k), at(k, k));
  torch::Tensor c = torch::atan2(-sign * at(i, j), at(i, i));
  // Gimbal lock (cos b ~ 0): R = Ri(a') Rj(b) with c = 0; column j of R is
  // Ri(a') e_j, which gives a'.
  const double lock = matrix.scalar_type() == torch::kFloat64 ? 1e-9 : 1e-5;
  // Always evaluated (no host sync on .any() for CUDA tensors).
  torch::Tensor locked = cos_b < lock;
  a = torch::where(locked, torch::atan2(sign * at(k, j), at(j, j)), a);
  c = torch::where(locked, torch::zeros_like(c), c);
  return torch::stack({a, b, c}, -1);
}

torch::Tensor matrix_to_6d(const torch::Tensor& matrix) {
  check_last_dims(matrix, {3, 3}, "matrix_to_6d");
  return torch::cat({matrix.select(-1, 0), matrix.select(-1, 1)}, -1);
}

torch::Tensor sixd_to_matrix(const torch::Tensor& sixd) {
  check_last_dims(sixd, {6}, "sixd_to_matrix");
  // Gram-Schmidt: the first column keeps its direction, the second loses its
  // component along the first; the third completes a right-handed frame.
  const double eps = sixd.scalar_type() == torch::kFloat64 ? 1e-12 : 1e-8;
  torch::Tensor a1 = sixd.narrow(-1, 0, 3);
  torch::Tensor a2 = sixd.narrow(-1, 3, 3);
  torch::Tensor b1 = a1 / a1.norm(2, -1, true).clamp_min(eps);
  torch::Tensor u2 = a2 - detail::dot_keep(b1, a2) * b1;
  torch::Tensor b2 = u2 / u2.norm(2, -1, true).clamp_min(eps);
  torch::Tensor b3 = detail::cross3(b1, b2);
  return torch::stack({b1, b2, b3}, -1);
}

torch::Tensor axis_angle_to_matrix(const torch::Tensor& axis_angle) {
  check_last_dims(axis_angle, {3}, "axis_angle_to_matrix");
  // Rodrigues with the unnormalised skew matrix K = [v]x:
  // R = I + A K + B K^2, A = sin(t)/t, B = (1 - cos t)/t^2. Near t = 0 the
  // Taylor series keeps value and gradient exact (no 0/0).
  torch::Tensor theta2 = (axis_angle * axis_angle).sum(-1);
  const double small = axis_angle.scalar_type() == torch::kFloat64 ? 1e-8 : 1e-4;
  torch::Tensor is_small = theta2 < small;
  torch::Tensor theta = torch::sqrt(torch::where(is_small, torch::ones_like(theta2), theta2));
  torch::Tensor a_large = torch::sin(theta) / theta;
  torch::Tensor b_large = (1 - torch::cos(theta)) / (theta * theta);
  torch::Tensor a_coef = torch::where(is_small, 1 - theta2 / 6 + theta2 * theta2 / 120, a_large);
  torch::Tensor b_coef = torch::where(is_small, 0.5 - theta2 / 24 + theta2 * theta2 / 720, b_large);
  auto v = axis_angle.unbind(-1);
  torch::Tensor zero = torch::zeros_like(v[0]);
  torch::Tensor skew = matrix_from_entries(zero, -v[2], v[1], v[2], zero, -v[0], -v[1], v[0], zero);
  torch::Tensor eye = torch::eye(3, axis_angle.options());
  return eye + a_coef.unsqueeze(-1).unsqueeze(-1) * skew +
         b_coef.unsqueeze(-1).unsqueeze(-1) * torch::matmul(skew, skew);
}

torch::Tensor geodesic_angle(const torch::Tensor& a, const torch::Tensor& b) {
  check_last_dims(a, {3, 3}, "geodesic_angle");
  check_last_dims(b, {3, 3}, "geodesic_angle");
  torch::Tensor m = torch::matmul(a.transpose(-1, -2), b);
  auto at = [&](int64_t r, int64_t c) { return m.select(-2, r).select(-1, c); };
  // |vee(skew(M))| = sin(angle), (trace - 1) / 2 = cos(angle); atan2 of the
  // two has a bounded derivative everywhere, unlike acos at +-1.
  torch::Tensor sx = at(2, 1) - at(1, 2);
  torch::Tensor sy = at(0, 2) - at(2, 0);
  torch::Tensor sz = at(1, 0) - at(0, 1);
  torch::Tensor sin_angle = 0.5 * safe_sqrt(sx * sx + sy * sy + sz * sz);
  torch::Tensor cos_angle = 0.5 * (at(0, 0) + at(1, 1) + at(2, 2) - 1);
  return torch::atan2(sin_angle, cos_angle);
}

torch::Tensor rotation_about_y(const torch::Tensor& angle) { return axis_rotation(1, angle); }

}  // namespace funphase::motion
