// Training on the synthetic periodic gait, exact resume, and generation
// along a straight line.
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/control/controller_run.h"
#include "funphase/control/generate.h"
#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"
#include "funphase/train/checkpoint.h"
#include "support/test_support.h"

namespace {

using namespace funphase::control;

// A phase from the known stride frequency: phi(t) = f·t − theta/2π, with
// theta the phase of the left toe's forward swing (character frame) at f, so
// one phase value means one pose in every clip. Returns [T, 2] (sin, cos).
torch::Tensor known_phase(const funphase::data::Clip& clip) {
  const double f = std::stod(clip.labels.at("stride_hz"));
  auto features = clip_features(clip);
  const int64_t toe = clip.skeleton.index_of("LeftToe");
  auto z = features.pose.select(1, 3 * toe + 2).to(torch::kFloat64);
  z = z - z.mean();
  auto t = torch::arange(clip.num_frames(), torch::kFloat64) / clip.fps;
  const double c = (z * torch::cos(2 * M_PI * f * t)).sum().item<double>();
  const double s = (z * torch::sin(2 * M_PI * f * t)).sum().item<double>();
  auto phi = 2 * M_PI * f * t - std::atan2(s, c);
  return torch::stack({torch::sin(phi), torch::cos(phi)}, 1).to(torch::kFloat32);
}

std::vector<ControllerClip> walk_clips(bool with_phase) {
  funphase::data::SyntheticOptions o;
  o.clips_per_style = 4;
  o.seconds = 8;
  o.fps = 30;
  o.styles = {funphase::data::default_gait_styles()[0]};  // walk
  std::vector<ControllerClip> out;
  int i = 0;
  for (auto& clip : funphase::data::synthetic_dataset(o)) {
    ControllerClip c;
    c.phase = with_phase ? known_phase(clip) : torch::Tensor();
    c.validation = i++ == 3;
    c.clip = std::move(clip);
    out.push_back(std::move(c));
  }
  return out;
}

ControllerRunInfo tiny_info(PhaseSource phase, int64_t steps) {
  ControllerRunInfo info;
  info.config.preset = "test";
  info.config.net.experts = 4;
  info.config.net.hidden = 64;
  info.config.net.layers = 3;
  info.config.net.gating_hidden = 16;
  info.config.net.dropout = 0.0;
  info.config.features.past_samples = 3;
  info.config.features.future_samples = 3;
  info.config.features.sample_seconds = 1.0 / 6;
  info.config.train.steps = steps;
  info.config.train.batch_size = 32;
  info.config.train.lr = 3e-3;
  info.config.train.min_lr = 1e-4;
  info.config.train.warmup_steps = 20;
  info.config.train.val_every = 100;
  info.config.train.checkpoint_every = 10;
  info.config.train.log_every = 10;
  info.phase = phase;
  info.fps = 30;
  info.styles = {"walk"};
  info.skeleton = funphase::data::synthetic_biped();
  return info;
}

TEST(ControllerTraining, KnownPhaseAdvancesAtTheStrideFrequency) {
  auto clips = walk_clips(true);
  // Consecutive phase vectors turn by 2π f / fps.
  const auto& c = clips[0];
  const double f = std::stod(c.clip.labels.at("stride_hz"));
  auto a = c.phase[10], b = c.phase[11];
  const double turned = std::atan2(a[0].item<double>() * b[1].item<double>() - a[1].item<double>() * b[0].item<double>(),
                                   (a * b).sum().item<double>());
  EXPECT_NEAR(std::abs(turned), 2 * M_PI * f / 30.0, 1e-4);
}

TEST(ControllerTraining, FollowsAStraightLine) {
  auto dir = funphase::testing::temp_dir("controller_line");
  auto clips = walk_clips(true);
  auto result = train_controller(tiny_info(PhaseSource::FunPhase, 500), clips, dir, false);
  EXPECT_EQ(result.steps_done, 500);
  EXPECT_LT(result.final_loss, 0.2);  // normalised MSE; a network that learnt nothing sits near 1
  auto controller = load_trained_controller(dir);
  EXPECT_EQ(controller.step, 500);
  EXPECT_EQ(controller.info.layout.phase_dim, 2);

  const double speed = 130;  // the walk's own speed
  auto path = make_path("line", speed, 6);
  GenerateOptions options;
  options.seconds = 6;
  auto generated = generate_along_path(controller, path, options);
  EXPECT_EQ(generated.clip.num_frames(), 180);
  EXPECT_EQ(generated.phase.size(0), 180);
  const auto& e = generated.error;
  EXPECT_LT(e.mean_distance_cm, 6.0);  // the hips sway about ±3 cm
  EXPECT_LT(e.mean_heading_deg, 3.0);
  // It walks, at about the asked speed (the path is 1.2 × longer than needed).
  EXPECT_NEAR(e.travelled_cm / 6.0, speed, 0.2 * speed);
  // The phase keeps turning: its angle advances by about 2π f per second.
  auto ph = generated.phase;
  auto angle = torch::atan2(ph.select(1, 0), ph.select(1, 1));
  auto step = torch::remainder(angle.slice(0, 1) - angle.slice(0, 0, -1) + M_PI, 2 * M_PI) - M_PI;
  EXPECT_NEAR(step.mean().item<double>() * 30 / (2 * M_PI), 0.9, 0.2);
  EXPECT_TRUE(std::isfinite(e.foot_sliding));
  std::fprintf(stderr, "line: distance %.2f cm (max %.2f), heading %.2f deg, %.0f cm/s, sliding %.4f\n",
               e.mean_distance_cm, e.max_distance_cm, e.mean_heading_deg, e.travelled_cm / 6.0, e.foot_sliding);
}

TEST(ControllerTraining, ResumeIsExact) {
  auto clips = walk_clips(false);
  auto whole = funphase::testing::temp_dir("controller_whole");
  auto split = funphase::testing::temp_dir("controller_split");
  auto info = tiny_info(PhaseSource::None, 20);
  info.config.net.dropout = 0.2;  // resumed dropout masks must match too
  train_controller(info, clips, whole, false);
  auto first = info;
  first.config.train.steps = 10;
  train_controller(first, clips, split, false);
  auto resumed = load_controller_run_info(split);
  resumed.config.train.steps = 20;
  // On other clips (one training clip gone) the features' statistics differ
  // from the checkpoint's: refused, and the run is left as it was.
  auto fewer = clips;
  fewer.erase(fewer.begin());
  try {
    train_controller(resumed, fewer, split, true);
    ADD_FAILURE() << "a resume on other clips was accepted";
  } catch (const funphase::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("checkpoint.pt: the clips' features differ"), std::string::npos) << what;
  }
  EXPECT_EQ(load_controller_run_info(split).config.train.steps, 10);
  auto r = train_controller(resumed, clips, split, true);
  EXPECT_EQ(r.first_step, 10);
  EXPECT_EQ(r.steps_done, 10);
  EXPECT_EQ(load_controller_run_info(split).config.train.steps, 20);  // the resume recorded its new total
  auto a = load_trained_controller(whole), b = load_trained_controller(split);
  auto pa = a.net->parameters(), pb = b.net->parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << "parameter " << i;
  EXPECT_TRUE(torch::equal(a.net->output_std, b.net->output_std));
}

// Statistics far below 1 (a skeleton in metres, not cm): the resume compares
// what the checkpoint stored (each std floored at 1e-3, constant features
// included) with the same floored values, so unchanged data resumes.
TEST(ControllerTraining, ResumesOnUnchangedDataAtAnyScale) {
  auto clips = walk_clips(false);
  for (auto& c : clips) {
    c.clip.root_positions = c.clip.root_positions * 0.01;
    for (auto& offset : c.clip.skeleton.offsets)
      for (double& v : offset) v *= 0.01;
  }
  auto dir = funphase::testing::temp_dir("controller_metres");
  auto info = tiny_info(PhaseSource::None, 5);
  train_controller(info, clips, dir, false);
  auto resumed = load_controller_run_info(dir);
  resumed.config.train.steps = 10;
  EXPECT_EQ(train_controller(resumed, clips, dir, true).first_step, 5);
}

TEST(ControllerTraining, RejectsMismatchedPhaseTracks) {
  auto clips = walk_clips(true);
  clips[1].phase = clips[1].phase.slice(0, 0, 10);
  EXPECT_THROW(train_controller(tiny_info(PhaseSource::FunPhase, 5), clips,
                                funphase::testing::temp_dir("controller_bad"), false),
               funphase::Error);
}

}  // namespace
