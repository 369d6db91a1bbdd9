// Writes one cross-implementation fixture for bench/python_peer/check_peer.py:
// a FunPhase model of the preset named on the command line (random weights,
// seed 0), a batch of random windows on a 7-joint skeleton, and everything
// our C++ computes from them — the encoding, a decode at times between frames
// for a subset of joints, the full training loss (paper Eq. 8, with FK and
// feet) and the gradient of every parameter. The Python peer rebuilds the
// network from the stored config and weights and must reproduce all of it.
//
//   peer_fixture PRESET[:function_ae|:at_query_time] OUT.safetensors
//   peer_fixture run:RUN_DIR OUT.safetensors
//
// With run:RUN_DIR the model is a trained run's, loaded as every funphase
// command loads it (its checkpoint.safetensors), and the fixture holds no
// weights: the peer must read them from that file (copied to
// OUT.safetensors.weights.safetensors) itself.
#include <cstdio>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "funphase/nn/config.h"
#include "funphase/nn/funphase_model.h"
#include "funphase/nn/graph_encoding.h"
#include "funphase/runtime/safetensors.h"
#include "funphase/train/losses.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/run.h"

namespace {

using namespace funphase;

constexpr int64_t kBatch = 3, kFrames = 12;
// A small tree with two feet (joints 3 and 6): root - spine - {left leg, right leg}.
const std::vector<int64_t> kParents = {-1, 0, 1, 2, 1, 4, 5};
const std::vector<int64_t> kFeet = {3, 6};

nn::FunPhaseConfig config_from_argument(const std::string& argument) {
  const auto colon = argument.find(':');
  nn::FunPhaseConfig c = nn::load_preset(argument.substr(0, colon));
  const std::string variant = colon == std::string::npos ? "" : argument.substr(colon + 1);
  if (variant == "function_ae") {
    c.use_phase = false;
  } else if (variant == "at_query_time") {
    c.latent_at_query_time = true;
  } else if (!variant.empty()) {
    throw Error("peer_fixture: unknown variant '" + variant + "' (function_ae, at_query_time)");
  }
  return c;
}

int run(const std::string& argument, const std::string& out_path) {
  torch::manual_seed(0);
  const bool trained_run = argument.rfind("run:", 0) == 0;
  nn::FunPhase model{nullptr};
  std::string weights_file;
  if (trained_run) {
    train::TrainedModel trained = train::load_trained_model(argument.substr(4), torch::kCPU);
    model = trained.model;
    // As the other fixtures: dropout is 0 (a training recipe this fixture
    // does not set), so training mode changes nothing.
    model->train();
    // A copy beside the fixture: the CLI tests resume this run later, which
    // rewrites its weights file, and the peer must read the weights used here.
    weights_file = out_path + ".weights.safetensors";
    std::filesystem::copy_file(train::weights_path(trained.dir / train::run_files::kCheckpoint), weights_file,
                               std::filesystem::copy_options::overwrite_existing);
  } else {
    model = nn::FunPhase(config_from_argument(argument));
  }
  const nn::FunPhaseConfig config = model->config();
  // float64 on both sides: the two implementations then agree to ~1e-12, so
  // any difference in what they compute stands out (float32 rounding alone,
  // amplified by the phase layer's ratios, reaches 1e-4 in some gradients).
  model->to(torch::kFloat64);
  torch::set_default_dtype(caffe2::TypeMeta::Make<double>());
  const int64_t joints = static_cast<int64_t>(kParents.size());

  torch::Tensor adjacency = torch::zeros({joints, joints});
  for (int64_t j = 1; j < joints; ++j) adjacency[j][kParents[j]] = adjacency[kParents[j]][j] = 1;
  nn::MotionInput in;
  in.rot6d = torch::randn({kBatch, kFrames, joints, 6});
  in.root = torch::randn({kBatch, kFrames, 3});
  in.times = (torch::arange(kFrames, torch::kFloat64) / 30.0).expand({kBatch, kFrames}).contiguous();
  in.joint_codes = nn::joint_codes_for(config, adjacency).to(torch::kFloat64).expand({kBatch, joints, -1}).contiguous();
  in.joint_mask = torch::ones({kBatch, joints}, torch::kBool);
  in.joint_mask[2][joints - 1] = false;  // one window with a padded joint: the encoder's key mask

  nn::EncodeResult enc = model->encode(in);
  // Between frames, past the input frames and past window_seconds (where a
  // latent read at query time wraps around), other times for each window,
  // joints in another order.
  torch::Tensor off_times = torch::arange(5, torch::kFloat64).unsqueeze(0) * 0.29 + 0.011 +
                            torch::arange(kBatch, torch::kFloat64).unsqueeze(1) * 0.05;
  torch::Tensor off_joints = torch::tensor({5, 0, 2}, torch::kInt64);
  nn::DecodeQuery off{off_times, in.joint_codes.index_select(1, off_joints)};
  nn::DecodeOutput off_out = model->decode(enc.decoder_latent, off);

  // The training loss on the input frames for a subset of joints.
  torch::Tensor query_joints = torch::tensor({0, 2, 3, 5, 6}, torch::kInt64);
  nn::DecodeOutput pred = model->decode(enc.decoder_latent, {in.times, in.joint_codes.index_select(1, query_joints)});
  torch::Tensor offsets = torch::randn({kBatch, joints, 3}) * 10.0;
  torch::Tensor root_mean = torch::tensor({1.0, 90.0, -2.0}), root_std = torch::tensor({30.0, 5.0, 40.0});
  torch::Tensor target_positions =
      motion::forward_kinematics(motion::sixd_to_matrix(in.rot6d), in.root * root_std + root_mean,
                                 offsets.unsqueeze(1), kParents)
          .positions;
  train::LossInputs li;
  li.pred_rot6d = pred.rot6d;
  li.pred_root = pred.root;
  li.target_rot6d = in.rot6d;
  li.target_root = in.root;
  li.target_positions = target_positions;
  li.query_joints = query_joints;
  li.query_times = in.times;
  li.joint_mask = in.joint_mask;
  li.offsets = offsets;
  li.root_mean = root_mean;
  li.root_std = root_std;
  li.skeleton_index = torch::zeros({kBatch}, torch::kInt64);
  li.parents = {kParents};
  li.feet = {kFeet};
  // Random poses move feet far and fast (feet 19-50 cm above their ground,
  // 1,600-2,900 cm/s, quartiles): thresholds near the medians put some
  // frame pairs in contact and leave others out, so both the contact test
  // and the sliding term are compared.
  li.contact_height_cm = 40.0;
  li.contact_speed_cm_s = 2300.0;
  train::LossWeights weights;
  weights.velocity = 0.1;  // every term in the total
  train::LossTerms terms = train::funphase_loss(li, weights);
  terms.total.backward();

  NamedTensors out;
  for (const auto& p : model->named_parameters()) {
    if (!trained_run) out.emplace_back("param." + p.key(), p.value());
    out.emplace_back("grad." + p.key(), p.value().grad());
  }
  auto add = [&](const std::string& name, const torch::Tensor& t) { out.emplace_back(name, t.detach()); };
  add("in.rot6d", in.rot6d);
  add("in.root", in.root);
  add("in.times", in.times);
  add("in.joint_codes", in.joint_codes);
  add("in.joint_mask", in.joint_mask);
  add("enc.latent", enc.latent);
  add("enc.decoder_latent", enc.decoder_latent);
  if (enc.params) {
    add("enc.shift", enc.params->shift);
    add("enc.amplitude", enc.params->amplitude);
    add("enc.frequency", enc.params->frequency);
    add("enc.offset", enc.params->offset);
  }
  add("off.times", off_times);
  add("off.joints", off_joints);
  add("off.rot6d", off_out.rot6d);
  add("off.root", off_out.root);
  add("loss.query_joints", query_joints);
  add("loss.offsets", offsets);
  add("loss.root_mean", root_mean);
  add("loss.root_std", root_std);
  add("loss.target_positions", target_positions);
  for (const auto& [name, t] : {std::pair<const char*, torch::Tensor>{"total", terms.total}, {"rotation", terms.rotation},
                                {"root", terms.root}, {"fk", terms.fk}, {"foot", terms.foot},
                                {"velocity", terms.velocity}}) {
    add(std::string("loss.") + name, t);
  }
  nlohmann::json config_json = config;
  nlohmann::json loss_json = {{"parents", kParents},
                              {"feet", kFeet},
                              {"contact_height_cm", li.contact_height_cm},
                              {"contact_speed_cm_s", li.contact_speed_cm_s},
                              {"velocity_min_dt_s", li.velocity_min_dt_s},
                              {"weights",
                               {{"rotation", weights.rotation},
                                {"root", weights.root},
                                {"fk", weights.fk},
                                {"foot", weights.foot},
                                {"velocity", weights.velocity}}}};
  std::map<std::string, std::string> metadata = {{"config", config_json.dump()}, {"loss", loss_json.dump()}};
  if (trained_run) metadata["weights"] = weights_file;
  write_safetensors(out_path, out, metadata);
  std::printf("peer_fixture: %s, %lld parameters -> %s\n", argument.c_str(),
              static_cast<long long>(model->parameter_count()), out_path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: peer_fixture PRESET[:function_ae|:at_query_time]|run:RUN_DIR OUT.safetensors\n");
    return 2;
  }
  try {
    return run(argv[1], argv[2]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "peer_fixture: %s\n", e.what());
    return 1;
  }
}
