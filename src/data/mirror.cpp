#include "funphase/data/mirror.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/sides.h"

namespace funphase::data {
namespace {

std::string joint_at(const motion::Skeleton& skeleton, int64_t joint) {
  return "skeleton '" + skeleton.name + "': joint '" + skeleton.names[static_cast<size_t>(joint)] + "'";
}

// The joint on the other side with the same key, for a sided joint.
int64_t sided_partner(const motion::Skeleton& skeleton, const std::vector<SidedName>& sides, int64_t joint) {
  const Side other = sides[joint].side == Side::Left ? Side::Right : Side::Left;
  int64_t found = -1, count = 0;
  for (size_t k = 0; k < sides.size(); ++k) {
    if (sides[k].side != other || sides[k].key != sides[joint].key) continue;
    found = static_cast<int64_t>(k);
    ++count;
  }
  if (count == 0) throw Error(joint_at(skeleton, joint) + " names a side but no joint of the other side matches it");
  if (count > 1) throw Error(joint_at(skeleton, joint) + " matches several joints of the other side");
  return found;
}

// A bone o_j (joint j's offset, in its parent's frame) reflected by the
// parent's S must land on its partner's bone: the test both the estimate and
// check_mirror_offsets apply.
bool bone_lands(const std::array<double, 9>& s, const motion::Vec3& own, const motion::Vec3& other) {
  double miss = 0, length = 0;
  for (int r = 0; r < 3; ++r) {
    double reflected = 0;
    for (int c = 0; c < 3; ++c) reflected += s[static_cast<size_t>(3 * r + c)] * own[c];
    miss += (reflected - other[r]) * (reflected - other[r]);
    length += own[r] * own[r];
  }
  return std::sqrt(miss) <= 0.1 * std::sqrt(length) + 0.5;
}

using Matrix3 = std::array<double, 9>;  // row-major

Matrix3 multiply(const Matrix3& a, const Matrix3& b) {
  Matrix3 c{};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      for (int col = 0; col < 3; ++col) c[3 * r + col] += a[3 * r + k] * b[3 * k + col];
  return c;
}

Matrix3 transposed(const Matrix3& a) {
  return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]};
}

double trace_of_product(const Matrix3& a_transposed_by, const Matrix3& b) {  // trace(a^T b)
  double t = 0;
  for (size_t i = 0; i < 9; ++i) t += a_transposed_by[i] * b[i];
  return t;
}

// The signed permutations with determinant -1 that carry each child bone of
// a joint onto its partner's (`bones`: {own, partner's}), and are their own
// inverse when `symmetric` (a midline joint is its own partner).
std::vector<Matrix3> allowed_reflections(const std::vector<std::pair<motion::Vec3, motion::Vec3>>& bones,
                                         bool symmetric) {
  std::vector<Matrix3> out;
  std::array<int, 3> perm{0, 1, 2};
  do {
    int inversions = 0;
    for (int x = 0; x < 3; ++x)
      for (int y = x + 1; y < 3; ++y) inversions += perm[x] > perm[y];
    const int parity = inversions % 2 == 0 ? 1 : -1;  // the permutation's sign: its determinant
    for (int signs = 0; signs < 8; ++signs) {
      std::array<int, 3> sign{signs & 1 ? -1 : 1, signs & 2 ? -1 : 1, signs & 4 ? -1 : 1};
      if (parity * sign[0] * sign[1] * sign[2] != -1) continue;
      Matrix3 s{};
      for (int r = 0; r < 3; ++r) s[static_cast<size_t>(3 * r + perm[r])] = sign[r];
      if (symmetric && s != transposed(s)) continue;
      if (std::all_of(bones.begin(), bones.end(),
                      [&](const auto& bone) { return bone_lands(s, bone.first, bone.second); }))
        out.push_back(s);
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  return out;
}

}  // namespace

std::vector<int64_t> mirror_partners(const motion::Skeleton& skeleton) {
  const int64_t count = skeleton.num_joints();
  std::vector<SidedName> sides;
  for (const auto& name : skeleton.names) sides.push_back(sided_name(name));
  std::vector<int64_t> partner(static_cast<size_t>(count));
  bool any_side = false;
  for (int64_t j = 0; j < count; ++j) {
    if (sides[j].side == Side::None) {
      partner[j] = j;
      continue;
    }
    any_side = true;
    partner[j] = sided_partner(skeleton, sides, j);
  }
  if (!any_side)
    throw Error("skeleton '" + skeleton.name +
                "': no joint name says its side (Left/Right, _L/_R, .L/.R, L_/R_, _L_/_R_), so there is no mirror "
                "image to make");
  for (int64_t j = 0; j < count; ++j) {
    const int64_t parent = skeleton.parents[j];
    if (parent < 0 && partner[j] != j) throw Error(joint_at(skeleton, j) + " is a root but names a side");
    const int64_t want = parent < 0 ? -1 : partner[parent];
    if (skeleton.parents[partner[j]] != want)
      throw Error(joint_at(skeleton, j) + " and its mirror partner '" + skeleton.names[partner[j]] +
                  "' hang from joints that are not mirror images of each other (or the side of a joint's name "
                  "was not recognised: Left/Right, _L/_R, .L/.R, L_/R_, _L_/_R_)");
  }
  return partner;
}

MirrorEstimate::MirrorEstimate(std::vector<int64_t> partner)
    : partner_(std::move(partner)),
      sum_(torch::zeros({static_cast<int64_t>(partner_.size()), 3, 3}, torch::kFloat64)) {}

void MirrorEstimate::add(const torch::Tensor& local_rotations) {
  TORCH_CHECK(local_rotations.dim() == 4 && local_rotations.size(1) == static_cast<int64_t>(partner_.size()) &&
                  local_rotations.size(2) == 3 && local_rotations.size(3) == 3,
              "MirrorEstimate::add: rotations must be [T, J, 3, 3] with J = ", partner_.size());
  torch::NoGradGuard no_grad;
  sum_ += local_rotations.to(torch::kFloat64).sum(0);
  frames_ += local_rotations.size(0);
}

namespace {

// The rotation nearest to each of sums [J, 3, 3] (SVD): chordal means, so a
// joint whose rotations spread widely still has a mean pose.
torch::Tensor chordal_means(const torch::Tensor& sums) {
  const auto [u, singular, vh] = torch::linalg_svd(sums, false);
  (void)singular;
  const torch::Tensor flip = torch::ones({sums.size(0), 3}, torch::kFloat64);
  flip.select(1, 2).copy_(torch::det(u.matmul(vh)));
  return (u * flip.unsqueeze(1)).matmul(vh);
}

Matrix3 entries(const torch::Tensor& m) {  // [3, 3] float64
  Matrix3 out{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[static_cast<size_t>(3 * r + c)] = m[r][c].item<double>();
  return out;
}

}  // namespace

MirrorMap MirrorEstimate::finish(const motion::Skeleton& skeleton) const {
  if (frames_ == 0) throw Error("mirror estimate: no frames to estimate the joints' reflections from");
  const int64_t count = static_cast<int64_t>(partner_.size());
  if (skeleton.num_joints() != count)
    throw Error("mirror estimate: skeleton '" + skeleton.name + "' has " + std::to_string(skeleton.num_joints()) +
                " joints, the estimate " + std::to_string(count));
  const torch::Tensor means = chordal_means(sum_);
  std::vector<Matrix3> mean;
  for (int64_t j = 0; j < count; ++j) mean.push_back(entries(means[j]));
  std::vector<std::vector<Matrix3>> allowed;
  for (int64_t j = 0; j < count; ++j) {
    std::vector<std::pair<motion::Vec3, motion::Vec3>> bones;
    for (int64_t child : skeleton.children(j)) bones.emplace_back(skeleton.offsets[child], skeleton.offsets[partner_[child]]);
    allowed.push_back(allowed_reflections(bones, partner_[j] == j));
    if (allowed.back().empty())
      throw Error(joint_at(skeleton, j) + ": no reflection carries its bones onto its mirror partner's ('" +
                  skeleton.names[partner_[j]] + "'): the skeleton is not left-right symmetric");
  }
  // How well S on joint j makes its partner's mirrored mean rotation,
  // left · L̄_p(j) · S with left = S_parent^T (M at a root), match L̄_j:
  // trace((left L̄_p S)^T L̄_j) = 1 + 2 cos(the angle between them).
  const Matrix3 m{-1, 0, 0, 0, 1, 0, 0, 0, 1};
  auto agreement = [&](int64_t j, const Matrix3& parent_s, const Matrix3& s) {
    return trace_of_product(multiply(multiply(transposed(parent_s), mean[partner_[j]]), s), mean[j]);
  };
  auto best_for_child = [&](int64_t child, const Matrix3& s) {
    double best = -3;
    for (const auto& c : allowed[child]) best = std::max(best, agreement(child, s, c));
    return best;
  };
  std::vector<Matrix3> chosen(static_cast<size_t>(count));
  MirrorMap map;
  map.partner = partner_;
  map.frames = frames_;
  map.agreement.assign(static_cast<size_t>(count), 0.0);
  for (int64_t j = 0; j < count; ++j) {  // parents first: each S_j needs its parent's
    const int64_t k = partner_[j];
    if (k < j) {  // the partner's, transposed: mirroring twice is the identity
      chosen[j] = transposed(chosen[k]);
      map.agreement[j] = map.agreement[k];
      continue;
    }
    const Matrix3 parent_s = skeleton.parents[j] < 0 ? m : chosen[skeleton.parents[j]];
    // A ball joint's own mean (a shoulder's) leans with one-sided gestures; its
    // children's (a hinged elbow's) hardly do: each choice is scored with
    // the best its children can then reach.
    double best_total = -1e300;
    for (const auto& s : allowed[j]) {
      double total = agreement(j, parent_s, s);
      for (int64_t child : skeleton.children(j)) total += best_for_child(child, s);
      if (total <= best_total) continue;
      best_total = total;
      chosen[j] = s;
      map.agreement[j] = agreement(j, parent_s, s);
    }
  }
  map.reflections = torch::zeros({count, 3, 3}, torch::kFloat32);
  auto out = map.reflections.accessor<float, 3>();
  for (int64_t j = 0; j < count; ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out[j][r][c] = static_cast<float>(chosen[j][static_cast<size_t>(3 * r + c)]);
  return map;
}

void check_mirror_offsets(const motion::Skeleton& skeleton, const MirrorMap& map) {
  const auto s = map.reflections.to(torch::kFloat64).contiguous();
  const auto at = s.accessor<double, 3>();
  for (int64_t j = 0; j < skeleton.num_joints(); ++j) {
    const int64_t parent = skeleton.parents[j];
    if (parent < 0) continue;
    std::array<double, 9> reflection{};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) reflection[static_cast<size_t>(3 * r + c)] = at[parent][r][c];
    if (!bone_lands(reflection, skeleton.offsets[j], skeleton.offsets[map.partner[j]]))
      throw Error(joint_at(skeleton, j) + ": its bone reflected misses its mirror partner '" +
                  skeleton.names[map.partner[j]] +
                  "' by more than a tenth of its length: the skeleton is not left-right symmetric");
  }
}

MirroredMotion mirror_motion(const torch::Tensor& local_rotations, const torch::Tensor& root_positions,
                             const std::vector<int64_t>& parents, const MirrorMap& map) {
  const int64_t count = static_cast<int64_t>(parents.size());
  if (local_rotations.dim() != 4 || local_rotations.size(1) != count || static_cast<int64_t>(map.partner.size()) != count)
    throw Error("mirror_motion: rotations [T, J, 3, 3], parents and the mirror map must have the same J (" +
                std::to_string(count) + " parents, " + std::to_string(map.partner.size()) + " partners)");
  const auto dtype = local_rotations.scalar_type();
  const torch::Tensor s = map.reflections.to(dtype);
  const torch::Tensor m = torch::diag(torch::tensor({-1.0, 1.0, 1.0}, torch::kFloat64).to(dtype));
  // The factor on the left of each joint's partner rotation: S_parent^T, or M at a root.
  std::vector<torch::Tensor> left;
  for (int64_t j = 0; j < count; ++j) left.push_back(parents[j] < 0 ? m : s[parents[j]].transpose(0, 1));
  MirroredMotion out;
  const torch::Tensor partners = local_rotations.index_select(1, torch::tensor(map.partner, torch::kInt64));
  out.local_rotations = torch::stack(left).matmul(partners).matmul(s);
  out.root_positions = root_positions * torch::tensor({-1.0, 1.0, 1.0}, torch::kFloat64).to(root_positions.scalar_type());
  return out;
}

}  // namespace funphase::data
