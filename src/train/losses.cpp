#include "funphase/train/losses.h"

#include <algorithm>
#include <cmath>

#include <torch/torch.h>

#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace funphase::train {
namespace {

constexpr double kCmToM = 0.01;

// Mean of `value` [B,...] over the entries where `mask` (broadcastable) is true.
torch::Tensor masked_mean(const torch::Tensor& value, const torch::Tensor& mask) {
  auto m = mask.to(value.dtype()).expand_as(value);
  return (value * m).sum() / m.sum().clamp_min(1.0);
}

// Global positions [b,Q,J,3] (cm) of windows `rows`, all with one skeleton.
torch::Tensor group_fk(const torch::Tensor& local_matrices, const torch::Tensor& root_cm,
                       const torch::Tensor& offsets, const std::vector<int64_t>& parents) {
  // offsets [b,J,3] -> [b,1,J,3] to broadcast over the query axis.
  return motion::forward_kinematics(local_matrices, root_cm, offsets.unsqueeze(1), parents).positions;
}

}  // namespace

namespace {

// The longest chain of bones from the root, cm (the root's own offset left out).
double skeleton_size(const motion::Skeleton& s) {
  std::vector<double> reach(static_cast<size_t>(s.num_joints()), 0.0);
  double longest = 0;
  for (int64_t j = 1; j < s.num_joints(); ++j) {
    const auto& o = s.offsets[static_cast<size_t>(j)];
    const int64_t p = s.parents[static_cast<size_t>(j)];
    const double from = p >= 0 ? reach[static_cast<size_t>(p)] : 0.0;
    reach[static_cast<size_t>(j)] = from + std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
    longest = std::max(longest, reach[static_cast<size_t>(j)]);
  }
  return longest;
}

}  // namespace

std::vector<double> skeleton_position_scales(const std::vector<motion::Skeleton>& skeletons) {
  std::vector<const motion::Skeleton*> firsts;  // first skeleton of each topology
  std::vector<size_t> topology_of;
  for (const auto& s : skeletons) {
    size_t t = 0;
    while (t < firsts.size() && !firsts[t]->same_topology(s)) ++t;
    if (t == firsts.size()) firsts.push_back(&s);
    topology_of.push_back(t);
  }
  if (firsts.size() < 2) return {};
  std::vector<double> size;
  double mean = 0;
  for (const auto* s : firsts) {
    size.push_back(std::max(skeleton_size(*s), 1e-3));
    mean += size.back() / static_cast<double>(firsts.size());
  }
  std::vector<double> scales;
  for (size_t t : topology_of) scales.push_back(mean / size[t]);
  return scales;
}

LossTerms funphase_loss(const LossInputs& in, const LossWeights& w) {
  LossTerms terms;

  // Rotation: geodesic angle between decoded and true rotations of the
  // decoded joints, over real (unpadded) joints.
  auto pred_m = motion::sixd_to_matrix(in.pred_rot6d);                        // [B,Q,Jq,3,3]
  auto target_m = motion::sixd_to_matrix(in.target_rot6d);                    // [B,Q,J,3,3]
  auto target_q = target_m.index_select(2, in.query_joints);                  // [B,Q,Jq,3,3]
  auto query_mask = in.joint_mask.index_select(1, in.query_joints).unsqueeze(1);  // [B,1,Jq]
  terms.rotation = masked_mean(motion::geodesic_angle(pred_m, target_q), query_mask);

  terms.root = torch::mse_loss(in.pred_root, in.target_root);

  // FK of the prediction: decoded joints replaced into the true pose.
  auto full_m = target_m.index_copy(2, in.query_joints, pred_m);
  auto root_cm = in.pred_root * in.root_std + in.root_mean;
  auto pred_pos = torch::zeros_like(in.target_positions);
  for (size_t s = 0; s < in.parents.size(); ++s) {
    auto rows = (in.skeleton_index == static_cast<int64_t>(s)).nonzero().flatten();
    if (rows.numel() == 0) continue;
    auto pos = group_fk(full_m.index_select(0, rows), root_cm.index_select(0, rows),
                        in.offsets.index_select(0, rows), in.parents[s]);
    pred_pos = pred_pos.index_copy(0, rows, pos);
  }
  auto joint_mask = in.joint_mask.unsqueeze(1).unsqueeze(-1);                 // [B,1,J,1]
  auto diff_m = (pred_pos - in.target_positions) * kCmToM;
  if (in.position_scale.defined()) diff_m = diff_m * in.position_scale.view({-1, 1, 1, 1});
  terms.fk = masked_mean(diff_m.pow(2), joint_mask);

  // Feet: sliding while the target foot is planted, and penetration.
  std::vector<torch::Tensor> slide_terms, depth_terms;
  const auto Q = in.query_times.size(1);
  for (size_t s = 0; s < in.feet.size() && Q >= 2; ++s) {
    if (in.feet[s].empty()) continue;
    auto rows = (in.skeleton_index == static_cast<int64_t>(s)).nonzero().flatten();
    if (rows.numel() == 0) continue;
    auto feet = torch::tensor(in.feet[s], torch::TensorOptions().dtype(torch::kInt64).device(pred_pos.device()));
    auto pf = pred_pos.index_select(0, rows).index_select(2, feet);            // [b,Q,F,3]
    auto tf = in.target_positions.index_select(0, rows).index_select(2, feet);
    auto times = in.query_times.index_select(0, rows);                         // [b,Q]
    auto dt = (times.slice(1, 1) - times.slice(1, 0, Q - 1)).clamp_min(1e-4).unsqueeze(-1);  // [b,Q-1,1]
    auto ground = std::get<0>(tf.select(-1, 1).reshape({tf.size(0), -1}).min(1));           // [b]
    auto height = tf.select(-1, 1) - ground.view({-1, 1, 1});                                // [b,Q,F]
    auto t_vel = (tf.slice(1, 1) - tf.slice(1, 0, Q - 1)).norm(2, -1) / dt;                   // cm/s
    auto contact = (height.slice(1, 1) < in.contact_height_cm) & (height.slice(1, 0, Q - 1) < in.contact_height_cm) &
                   (t_vel < in.contact_speed_cm_s);                                          // [b,Q-1,F]
    auto p_step = pf.slice(1, 1) - pf.slice(1, 0, Q - 1);
    auto p_hvel = torch::stack({p_step.select(-1, 0), p_step.select(-1, 2)}, -1).norm(2, -1) / dt * kCmToM;  // m/s
    slide_terms.push_back((p_hvel.pow(2) * contact.to(p_hvel.dtype())).sum());
    slide_terms.push_back(contact.sum().to(p_hvel.dtype()));
    auto depth = (ground.view({-1, 1, 1}) - pf.select(-1, 1)).clamp_min(0.0) * kCmToM;
    depth_terms.push_back(depth.pow(2).mean());
  }
  auto zero = torch::zeros({}, in.pred_root.options());
  torch::Tensor slide = zero, depth = zero;
  if (!slide_terms.empty()) {
    torch::Tensor num = zero, den = zero;
    for (size_t i = 0; i < slide_terms.size(); i += 2) {
      num = num + slide_terms[i];
      den = den + slide_terms[i + 1];
    }
    slide = num / den.clamp_min(1.0);
    depth = torch::stack(depth_terms).mean();
  }
  terms.foot = slide + depth;
  terms.velocity = zero;
  if (Q >= 2) {
    auto dt = (in.query_times.slice(1, 1) - in.query_times.slice(1, 0, Q - 1));  // [B,Q-1]
    auto pair = (dt >= in.velocity_min_dt_s).unsqueeze(-1).unsqueeze(-1) & joint_mask;  // [B,Q-1,J,1]
    auto step = diff_m.slice(1, 1) - diff_m.slice(1, 0, Q - 1);                      // m, [B,Q-1,J,3]
    auto rate = step / dt.clamp_min(in.velocity_min_dt_s).unsqueeze(-1).unsqueeze(-1);  // m/s
    terms.velocity = masked_mean(rate.pow(2), pair);
  }
  terms.pred_positions = pred_pos;
  terms.total = w.rotation * terms.rotation + w.root * terms.root + w.fk * terms.fk + w.foot * terms.foot;
  if (w.velocity > 0) terms.total = terms.total + w.velocity * terms.velocity;
  return terms;
}

torch::Tensor phase_consistency_loss(const nn::PhaseParams& a, const nn::PhaseParams& b, const torch::Tensor& moved) {
  TORCH_CHECK(a.shift.sizes() == b.shift.sizes() && moved.dim() == 1 && moved.size(0) == a.shift.size(0),
              "phase_consistency_loss: parameters [B,C] of one shape and moved [B] expected");
  auto per_window = 2.0 * M_PI * 0.5 * (a.frequency + b.frequency);                   // turns per window, [B,C]
  auto mismatch = b.shift - a.shift + per_window * moved.to(per_window.dtype()).unsqueeze(-1);  // cycles
  auto weight = (a.amplitude * b.amplitude).detach();
  weight = weight / weight.sum(-1, true).clamp_min(1e-12);  // each window's channels sum to 1
  return ((1.0 - torch::cos(2.0 * M_PI * mismatch)) * weight).sum(-1).mean();
}

}  // namespace funphase::train
