// Quaternions (w, x, y, z): products, rotation of vectors, conversion to and
// from matrices, and SLERP. Conventions in include/funphase/motion/rotation.h.
#include <torch/torch.h>

#include "funphase/motion/rotation.h"
#include "vector_ops.h"

namespace funphase::motion {
namespace {

void check_quat(const torch::Tensor& q, const char* what) {
  TORCH_CHECK(q.dim() >= 1 && q.size(-1) == 4, what, ": expected [..., 4], got ", q.sizes());
}

}  // namespace

torch::Tensor quat_to_matrix(const torch::Tensor& quat) {
  check_quat(quat, "quat_to_matrix");
  auto q = quat.unbind(-1);
  const torch::Tensor &w = q[0], &x = q[1], &y = q[2], &z = q[3];
  // s = 2 / |q|^2 makes the result a rotation even for slightly non-unit input.
  torch::Tensor s = 2.0 / (w * w + x * x + y * y + z * z);
  return detail::matrix_from_entries(1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y),
                                     s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x),
                                     s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y));
}

torch::Tensor matrix_to_quat(const torch::Tensor& matrix) {
  TORCH_CHECK(matrix.dim() >= 2 && matrix.size(-1) == 3 && matrix.size(-2) == 3,
              "matrix_to_quat: expected [..., 3, 3], got ", matrix.sizes());
  auto at = [&](int64_t r, int64_t c) { return matrix.select(-2, r).select(-1, c); };
  torch::Tensor m00 = at(0, 0), m11 = at(1, 1), m22 = at(2, 2);
  // Shepperd's method: 4 q_i^2 = 1 +- m00 +- m11 +- m22 for each component;
  // the largest (>= 1/4 for a rotation) is taken from its square root and the
  // others from the off-diagonal sums divided by it.
  torch::Tensor squares = torch::stack({1 + m00 + m11 + m22, 1 + m00 - m11 - m22,
                                        1 - m00 + m11 - m22, 1 - m00 - m11 + m22}, -1);
  // Clamping keeps the unused branches finite (and their gradients zero);
  // the chosen one has squares >= 1 and is unaffected.
  torch::Tensor big = 0.5 * torch::sqrt(squares.clamp_min(0.25));
  auto b = big.unbind(-1);
  torch::Tensor d21 = at(2, 1) - at(1, 2), d02 = at(0, 2) - at(2, 0), d10 = at(1, 0) - at(0, 1);
  torch::Tensor s01 = at(0, 1) + at(1, 0), s02 = at(0, 2) + at(2, 0), s12 = at(1, 2) + at(2, 1);
  torch::Tensor from_w = torch::stack({b[0], d21 / (4 * b[0]), d02 / (4 * b[0]), d10 / (4 * b[0])}, -1);
  torch::Tensor from_x = torch::stack({d21 / (4 * b[1]), b[1], s01 / (4 * b[1]), s02 / (4 * b[1])}, -1);
  torch::Tensor from_y = torch::stack({d02 / (4 * b[2]), s01 / (4 * b[2]), b[2], s12 / (4 * b[2])}, -1);
  torch::Tensor from_z = torch::stack({d10 / (4 * b[3]), s02 / (4 * b[3]), s12 / (4 * b[3]), b[3]}, -1);
  torch::Tensor candidates = torch::stack({from_w, from_x, from_y, from_z}, -2);  // [..., 4, 4]
  torch::Tensor best = squares.detach().argmax(-1, /*keepdim=*/true);             // [..., 1]
  auto index_shape = best.sizes().vec();
  index_shape.push_back(4);
  torch::Tensor index = best.unsqueeze(-1).expand(index_shape);
  torch::Tensor quat = candidates.gather(-2, index).squeeze(-2);
  torch::Tensor sign = torch::where(quat.select(-1, 0) < 0, -torch::ones_like(m00), torch::ones_like(m00));
  return quat * sign.unsqueeze(-1);
}

torch::Tensor quat_multiply(const torch::Tensor& a, const torch::Tensor& b) {
  check_quat(a, "quat_multiply");
  check_quat(b, "quat_multiply");
  auto p = a.unbind(-1);
  auto q = b.unbind(-1);
  return torch::stack({p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
                       p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
                       p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
                       p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]},
                      -1);
}

torch::Tensor quat_conjugate(const torch::Tensor& q) {
  check_quat(q, "quat_conjugate");
  return torch::cat({q.narrow(-1, 0, 1), -q.narrow(-1, 1, 3)}, -1);
}

torch::Tensor quat_normalize(const torch::Tensor& q) {
  check_quat(q, "quat_normalize");
  const double eps = q.scalar_type() == torch::kFloat64 ? 1e-12 : 1e-8;
  return q / q.norm(2, -1, true).clamp_min(eps);
}

torch::Tensor quat_rotate(const torch::Tensor& q, const torch::Tensor& v) {
  check_quat(q, "quat_rotate");
  TORCH_CHECK(v.dim() >= 1 && v.size(-1) == 3, "quat_rotate: expected v [..., 3], got ", v.sizes());
  // v' = v + 2 w (u x v) + 2 u x (u x v), u the vector part: two cross
  // products instead of a full quaternion sandwich.
  torch::Tensor w = q.narrow(-1, 0, 1);
  torch::Tensor u = q.narrow(-1, 1, 3);
  torch::Tensor uv = detail::cross3(u, v);
  return v + 2 * (w * uv + detail::cross3(u, uv));
}

torch::Tensor quat_slerp(const torch::Tensor& q0, const torch::Tensor& q1, const torch::Tensor& t) {
  check_quat(q0, "quat_slerp");
  check_quat(q1, "quat_slerp");
  const int64_t quat_dims = std::max(q0.dim(), q1.dim());
  // t is either [...] or already [..., 1].
  torch::Tensor tt = (t.dim() == quat_dims && t.size(-1) == 1) ? t : t.unsqueeze(-1);
  tt = tt.to(q0.scalar_type());
  torch::Tensor dot = detail::dot_keep(q0, q1);
  // q and -q are the same rotation: interpolate towards the nearer one.
  torch::Tensor flip = torch::where(dot < 0, -torch::ones_like(dot), torch::ones_like(dot));
  torch::Tensor target = q1 * flip;
  dot = dot * flip;
  const double near_one = q0.scalar_type() == torch::kFloat64 ? 1 - 1e-10 : 1 - 1e-5;
  torch::Tensor nearly_equal = dot > near_one;
  // Keep acos away from 1 in the branch not taken so its gradient stays finite.
  torch::Tensor theta = torch::acos(torch::where(nearly_equal, torch::zeros_like(dot), dot.clamp_max(1)));
  torch::Tensor sin_theta = torch::sin(theta);
  torch::Tensor spherical =
      (torch::sin((1 - tt) * theta) * q0 + torch::sin(tt * theta) * target) / sin_theta;
  torch::Tensor linear = quat_normalize((1 - tt) * q0 + tt * target);
  return torch::where(nearly_equal, linear, spherical);
}

}  // namespace funphase::motion
