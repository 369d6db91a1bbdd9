#include "funphase/train/inbetween_eval.h"

#include <algorithm>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/batch.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/trainer.h"

namespace funphase::train {

std::vector<int64_t> keyframes(int64_t frames, int64_t distance) {
  if (distance < 1) throw Error("keyframe distance must be >= 1, got " + std::to_string(distance));
  std::vector<int64_t> keys;
  for (int64_t k = 0; k < frames; k += distance) keys.push_back(k);
  if (keys.back() != frames - 1) keys.push_back(frames - 1);
  return keys;
}

std::pair<torch::Tensor, torch::Tensor> slerp_inbetween(const torch::Tensor& rot6d, const torch::Tensor& root,
                                                        const std::vector<int64_t>& keys) {
  const int64_t T = rot6d.size(1);
  auto quat = motion::matrix_to_quat(motion::sixd_to_matrix(rot6d));  // [B,T,J,4]
  // For every frame: the keyframes before and after it, and the blend weight.
  std::vector<int64_t> lo(static_cast<size_t>(T)), hi(static_cast<size_t>(T));
  std::vector<float> w(static_cast<size_t>(T));
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    for (int64_t t = keys[i]; t <= keys[i + 1]; ++t) {
      lo[static_cast<size_t>(t)] = keys[i];
      hi[static_cast<size_t>(t)] = keys[i + 1];
      w[static_cast<size_t>(t)] = static_cast<float>(t - keys[i]) / static_cast<float>(keys[i + 1] - keys[i]);
    }
  }
  auto opts = torch::TensorOptions().dtype(torch::kInt64).device(rot6d.device());
  auto lo_t = torch::tensor(lo, opts), hi_t = torch::tensor(hi, opts);
  auto weight = torch::tensor(w).to(rot6d.device());
  auto q0 = quat.index_select(1, lo_t), q1 = quat.index_select(1, hi_t);
  auto q = motion::quat_slerp(q0, q1, weight.view({1, T, 1}).expand({quat.size(0), T, quat.size(2)}));
  auto r0 = root.index_select(1, lo_t), r1 = root.index_select(1, hi_t);
  auto r = r0 + (r1 - r0) * weight.view({1, T, 1});
  return {motion::matrix_to_6d(motion::quat_to_matrix(q)), r};
}

std::pair<torch::Tensor, torch::Tensor> enforce_keyframes(const torch::Tensor& pred_rot6d, const torch::Tensor& pred_root,
                                                          const torch::Tensor& truth_rot6d, const torch::Tensor& truth_root,
                                                          const std::vector<int64_t>& keys) {
  auto predicted = motion::sixd_to_matrix(pred_rot6d);
  auto error = motion::sixd_to_matrix(truth_rot6d).matmul(predicted.transpose(-1, -2));  // truth = error · predicted
  auto [error_between, offset_between] = slerp_inbetween(motion::matrix_to_6d(error), truth_root - pred_root, keys);
  return {motion::matrix_to_6d(motion::sixd_to_matrix(error_between).matmul(predicted)), pred_root + offset_between};
}

data::Clip enforce_clip_keyframes(const data::Clip& decoded, const data::Clip& source, int64_t every) {
  if (every < 1) throw Error("keyframe distance must be >= 1, got " + std::to_string(every));
  if (decoded.num_frames() != source.num_frames() || decoded.rotations.size(1) != source.rotations.size(1)) {
    throw Error("enforcing keyframes: the decoded clip has " + std::to_string(decoded.num_frames()) + " frames of " +
                std::to_string(decoded.rotations.size(1)) + " joints, the keyframes' clip " +
                std::to_string(source.num_frames()) + " of " + std::to_string(source.rotations.size(1)));
  }
  const int64_t T = decoded.num_frames();
  std::vector<int64_t> keys;
  for (int64_t t = 0; t < T; t += every) keys.push_back(t);
  if (keys.back() != T - 1) keys.push_back(T - 1);
  if (keys.size() < 2) return decoded;  // one frame: nothing between keyframes
  auto sixd = [](const torch::Tensor& q) { return motion::matrix_to_6d(motion::quat_to_matrix(q)).unsqueeze(0); };
  auto [rot6d, root] = enforce_keyframes(sixd(decoded.rotations), decoded.root_positions.unsqueeze(0),
                                         sixd(source.rotations), source.root_positions.unsqueeze(0), keys);
  data::Clip out = decoded;
  out.rotations = motion::matrix_to_quat(motion::sixd_to_matrix(rot6d[0])).contiguous();
  out.root_positions = root[0].contiguous();
  return out;
}

std::vector<InbetweenRow> evaluate_inbetween(TrainedModel& trained, std::vector<data::Clip> clips, data::Split split,
                                             const std::vector<int64_t>& distances, int64_t window_frames,
                                             int64_t max_windows, bool clips_carry_split) {
  torch::NoGradGuard no_grad;
  data::DatasetOptions options = trained.meta.options;
  if (clips_carry_split) options.split_in_time = false;
  options.window_frames = window_frames;
  options.stride = window_frames;
  data::MotionDataset dataset(std::move(clips), options, &trained.meta);
  auto all = dataset.windows(split);
  if (all.empty()) throw Error(std::string("no ") + data::split_name(split) + " windows of " +
                               std::to_string(window_frames) + " frames in the data");
  std::vector<data::WindowRef> refs;
  const auto n = static_cast<int64_t>(all.size());
  for (int64_t i = 0; i < std::min(n, max_windows); ++i) refs.push_back(all[static_cast<size_t>(i * n / std::min(n, max_windows))]);
  // The run's joint codes, by the evaluation dataset's skeleton order.
  std::vector<SkeletonCodes> codes;
  for (const auto& s : dataset.skeletons()) {
    codes.push_back({s, trained.skeletons[static_cast<size_t>(skeleton_for(trained, s, "evaluation data"))].codes});
  }
  auto device = trained.device;

  std::vector<InbetweenRow> rows;
  for (int64_t distance : distances) {
    InbetweenRow row;
    row.keyframe_distance = distance;
    JointErrorSums model_errors, slerp_errors, enforced_errors;
    for (size_t first = 0; first < refs.size(); first += 32) {
      std::vector<data::WindowRef> chunk(refs.begin() + static_cast<std::ptrdiff_t>(first),
                                         refs.begin() + static_cast<std::ptrdiff_t>(std::min(refs.size(), first + 32)));
      auto batch = data::make_batch(dataset, chunk, device);
      const int64_t T = batch.times.size(1), J = batch.rot6d.size(2);
      auto keys = keyframes(T, distance);
      auto key_index = torch::tensor(keys, torch::TensorOptions().dtype(torch::kInt64).device(device));
      auto input = model_input(batch, codes);
      nn::MotionInput sparse = input;
      sparse.rot6d = input.rot6d.index_select(1, key_index);
      sparse.root = input.root.index_select(1, key_index);
      sparse.times = input.times.index_select(1, key_index);
      auto model_out = trained.model->forward(sparse, {batch.times, input.joint_codes});
      auto [slerp_rot, slerp_root_cm] = slerp_inbetween(batch.rot6d, batch.root, keys);
      nn::DecodeOutput slerp_out{slerp_rot, (slerp_root_cm - batch.root_mean) / batch.root_std};
      auto frames = torch::arange(T, torch::kInt64), all_joints = torch::arange(J, torch::kInt64);
      auto score = [&](const nn::DecodeOutput& out, JointErrorSums& errors) {
        auto terms = funphase_loss(loss_inputs(batch, out, frames, all_joints, dataset));
        errors.add(batch, terms.pred_positions, out.rot6d);
      };
      score(model_out, model_errors);
      score(slerp_out, slerp_errors);
      auto [enforced_rot, enforced_root_cm] =
          enforce_keyframes(model_out.rot6d, model_out.root * batch.root_std + batch.root_mean, batch.rot6d, batch.root, keys);
      score(nn::DecodeOutput{enforced_rot, (enforced_root_cm - batch.root_mean) / batch.root_std}, enforced_errors);
      row.windows += static_cast<int64_t>(chunk.size());
    }
    row.model_position_cm = model_errors.mean_position_cm();
    row.slerp_position_cm = slerp_errors.mean_position_cm();
    row.model_rotation_rad = model_errors.mean_rotation_rad();
    row.slerp_rotation_rad = slerp_errors.mean_rotation_rad();
    row.enforced_position_cm = enforced_errors.mean_position_cm();
    row.enforced_rotation_rad = enforced_errors.mean_rotation_rad();
    rows.push_back(row);
  }
  return rows;
}

}  // namespace funphase::train
