// Rotation conversions, all batched over leading dimensions, differentiable,
// and device/dtype preserving (float32 or float64 in, same out).
//
// Conventions (used everywhere in funphase):
// - Rotation matrices act on column vectors: v' = R v. Shapes [..., 3, 3].
// - Quaternions are (w, x, y, z), shape [..., 4]; unit norm expected.
// - Euler angles are in RADIANS, shape [..., 3], with the angles listed in the
//   order of `order`. `order` is a permutation of "XYZ" read as a BVH channel
//   order: "ZXY" (channels Zrotation Xrotation Yrotation) means
//   R = Rz(angles[...,0]) * Rx(angles[...,1]) * Ry(angles[...,2]).
// - 6D (Zhou et al. 2019) is the FIRST TWO COLUMNS of R, shape [..., 6]:
//   [R00, R10, R20, R01, R11, R21]. 6D -> matrix by Gram-Schmidt.
#pragma once

#include <string>

#include <torch/types.h>

namespace funphase::motion {

// Throws funphase::Error unless `order` is a permutation of "XYZ".
void validate_euler_order(const std::string& order);

torch::Tensor euler_to_matrix(const torch::Tensor& angles, const std::string& order);
// Inverse of euler_to_matrix; at gimbal lock the first angle absorbs the
// redundant degree of freedom (the third is set to 0). Not differentiable there.
torch::Tensor matrix_to_euler(const torch::Tensor& matrix, const std::string& order);

torch::Tensor quat_to_matrix(const torch::Tensor& quat);
// Returns the quaternion with w >= 0 (numerically stable branch selection).
torch::Tensor matrix_to_quat(const torch::Tensor& matrix);
torch::Tensor quat_multiply(const torch::Tensor& a, const torch::Tensor& b);
torch::Tensor quat_conjugate(const torch::Tensor& q);
torch::Tensor quat_normalize(const torch::Tensor& q);
// Rotates vectors v [..., 3] by quaternions q [..., 4] (broadcasting).
torch::Tensor quat_rotate(const torch::Tensor& q, const torch::Tensor& v);

torch::Tensor matrix_to_6d(const torch::Tensor& matrix);
torch::Tensor sixd_to_matrix(const torch::Tensor& sixd);

// Axis-angle (rotation vector, radians * unit axis) [..., 3] -> matrix.
torch::Tensor axis_angle_to_matrix(const torch::Tensor& axis_angle);

// Geodesic angle in radians, in [0, pi], between rotation matrices a and b
// [..., 3, 3] (broadcasting). Computed as atan2(|vee(skew(a^T b))|, (tr-1)/2)
// so the gradient stays finite at 0 and at pi (acos's does not).
torch::Tensor geodesic_angle(const torch::Tensor& a, const torch::Tensor& b);

// Spherical linear interpolation between unit quaternions q0, q1 [..., 4] at
// t (tensor broadcastable to [...], or [..., 1]) in [0, 1]. Takes the short
// way (flips q1 when dot < 0); falls back to normalised lerp when the two are
// nearly equal. slerp(q0, q1, 0) = q0, slerp(q0, q1, 1) = ±q1.
torch::Tensor quat_slerp(const torch::Tensor& q0, const torch::Tensor& q1, const torch::Tensor& t);

// Rotation about the +Y (up) axis by `angle` radians [...] -> [..., 3, 3].
torch::Tensor rotation_about_y(const torch::Tensor& angle);

}  // namespace funphase::motion
