// Per-frame features and paths: round trips and hand-computed values.
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/control/features.h"
#include "funphase/control/generate.h"
#include "funphase/control/path.h"
#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"
#include "funphase/motion/rotation.h"
#include "support/test_support.h"

namespace {

using namespace funphase::control;

funphase::data::Clip walk(double heading) {
  return funphase::data::synthesize_gait(funphase::data::default_gait_styles()[0], 3.0, 30.0, 11, heading);
}

FeatureLayout layout_for(const funphase::data::Clip& clip) {
  FeatureLayout l;
  l.joints = clip.num_joints();
  l.past = 3;
  l.future = 4;
  l.step_frames = 5;
  return l;
}

TEST(ControlFeatures, TurnMatchesYawConvention) {
  // The facing direction of yaw is turn((0, 1), yaw) = (sin yaw, cos yaw).
  auto v = turn(torch::tensor({0.0, 1.0}, torch::kFloat64), torch::tensor(0.3, torch::kFloat64));
  EXPECT_NEAR(v[0].item<double>(), std::sin(0.3), 1e-12);
  EXPECT_NEAR(v[1].item<double>(), std::cos(0.3), 1e-12);
  auto back = turn(v, torch::tensor(-0.3, torch::kFloat64));
  EXPECT_NEAR(back[0].item<double>(), 0.0, 1e-12);
  EXPECT_NEAR(back[1].item<double>(), 1.0, 1e-12);
}

TEST(ControlFeatures, PoseRoundTripsToTheClip) {
  auto clip = walk(1.1);
  auto f = clip_features(clip);
  const int64_t J = clip.num_joints();
  ASSERT_EQ(f.pose.sizes(), (std::vector<int64_t>{clip.num_frames(), 12 * J}));
  torch::Tensor rotations, root;
  pose_to_clip(f.pose, f.origin, f.yaw, J, rotations, root);
  EXPECT_TRUE(torch::allclose(root, clip.root_positions, 1e-3, 1e-3));
  auto a = funphase::motion::quat_to_matrix(rotations), b = funphase::motion::quat_to_matrix(clip.rotations);
  EXPECT_LT((a - b).abs().max().item<double>(), 1e-4);
  // The root stands at the character frame's origin: x = z = 0 there.
  EXPECT_LT(f.pose.slice(1, 0, 1).abs().max().item<double>(), 1e-3);
  EXPECT_LT(f.pose.slice(1, 2, 3).abs().max().item<double>(), 1e-3);
}

TEST(ControlFeatures, WalkingForwardIsPlusZInTheCharacterFrame) {
  // Whatever the world heading, the synthetic walk goes forward (+Z of the
  // character frame) at its speed: about speed · 5 frames / 30 fps per sample.
  for (double heading : {0.0, 2.0, -2.5}) {
    auto clip = walk(heading);
    auto f = clip_features(clip);
    EXPECT_NEAR(f.yaw[40].item<double>(), heading, 0.1);
    auto l = layout_for(clip);
    auto traj = trajectory_features(f, l).view({clip.num_frames(), l.trajectory_points(), 4});
    const double speed = std::stod(clip.labels.at("speed_cm_s"));
    auto next = traj[40][l.past + 1];  // one sample ahead
    EXPECT_NEAR(next[0].item<double>(), 0.0, 6.0);  // the hips sway sideways
    EXPECT_NEAR(next[1].item<double>(), speed * 5 / 30.0, 3.0);
    EXPECT_NEAR(next[3].item<double>(), 1.0, 0.01);
    auto prev = traj[40][l.past - 1];
    EXPECT_NEAR(prev[1].item<double>(), -speed * 5 / 30.0, 3.0);
  }
}

TEST(ControlFeatures, RootUpdatesAccumulateToTheTrajectory) {
  auto clip = walk(0.7);
  auto f = clip_features(clip);
  auto l = layout_for(clip);
  auto pairs = frame_pairs(f, l, torch::Tensor(), torch::Tensor());
  const int64_t T = clip.num_frames();
  EXPECT_EQ(pairs.input.size(1), l.input_dim());
  EXPECT_EQ(pairs.output.size(1), l.output_dim());
  EXPECT_EQ(pairs.gating.size(1), 3 * l.joints);  // velocities without phase
  double x = f.origin[0][0].item<double>(), z = f.origin[0][1].item<double>(), yaw = f.yaw[0].item<double>();
  for (int64_t t = 0; t + 1 < T; ++t) {
    const auto* y = pairs.output[t].data_ptr<float>() + l.output_root_offset();
    x += std::cos(yaw) * y[0] + std::sin(yaw) * y[1];
    z += -std::sin(yaw) * y[0] + std::cos(yaw) * y[1];
    yaw += y[2];
  }
  EXPECT_NEAR(x, f.origin[T - 1][0].item<double>(), 1e-2);
  EXPECT_NEAR(z, f.origin[T - 1][1].item<double>(), 1e-2);
  EXPECT_NEAR(std::remainder(yaw - f.yaw[T - 1].item<double>(), 2 * M_PI), 0.0, 1e-4);
}

TEST(ControlFeatures, PhaseUpdateTurnsAndScales) {
  auto clip = walk(0.0);
  auto f = clip_features(clip);
  auto l = layout_for(clip);
  l.phase_dim = 2;
  l.styles = 2;
  const int64_t T = clip.num_frames();
  auto phase = torch::stack({torch::sin(torch::arange(T) * 0.2), torch::cos(torch::arange(T) * 0.2)}, 1);
  auto pairs = frame_pairs(f, l, phase, torch::tensor({0.0, 1.0}));
  EXPECT_TRUE(torch::allclose(pairs.gating, phase.slice(0, 0, T - 1).to(torch::kFloat32)));
  // The angle atan2(sin, cos) advances by 0.2 a frame, the amplitude is 1.
  auto update = pairs.output.slice(1, l.output_phase_offset(), l.output_dim());
  EXPECT_TRUE(torch::allclose(update.select(1, 0), torch::full({T - 1}, 0.2f), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(update.select(1, 1), torch::ones({T - 1}), 1e-5, 1e-5));
  // Applying the update gives the next phase vectors back.
  auto next = apply_phase_update(phase.slice(0, 0, T - 1).to(torch::kFloat32), update);
  EXPECT_TRUE(torch::allclose(next, phase.slice(0, 1, T).to(torch::kFloat32), 1e-5, 1e-5));
  EXPECT_EQ(pairs.input[3][l.input_style_offset() + 1].item<float>(), 1.0f);
  EXPECT_TRUE(torch::allclose(pairs.input.slice(1, l.input_phase_offset(), l.input_dim()), pairs.gating));
}

TEST(ControlPath, LineAndCircleKnownAnswers) {
  auto line = make_path("line", 100, 10);
  EXPECT_NEAR(line.length(), 1200, 1e-9);
  double d = 0;
  auto p = line.closest(30, 500, &d);
  EXPECT_NEAR(d, 30, 1e-9);
  EXPECT_NEAR(p.s, 500, 1e-9);
  EXPECT_NEAR(p.yaw, 0, 1e-12);
  EXPECT_EQ(line.at(5000).speed, 0.0);  // past the end of an open path

  auto circle = make_path("circle", 100, 20);  // r = 2000 / 2π
  const double r = 2000 / (2 * M_PI);
  EXPECT_TRUE(circle.closed());
  EXPECT_NEAR(circle.length(), 2 * M_PI * r, 0.01 * r);
  circle.closest(r, 0, &d);  // the centre
  EXPECT_NEAR(d, r, 0.01 * r);
  auto start = circle.at(0);
  EXPECT_NEAR(start.x, 0, 1e-9);
  EXPECT_NEAR(circle.at(circle.length() + 10).s, 10, 1e-6);  // wraps
  EXPECT_GT(start.yaw, 0);  // turning toward +X

  auto zig = make_path("zigzag", 100, 10);
  EXPECT_NEAR(zig.at(1).yaw, M_PI / 4, 1e-9);
}

TEST(ControlPath, FilesAndErrors) {
  auto dir = funphase::testing::temp_dir("control_path");
  auto file = dir / "p.json";
  std::ofstream(file) << R"({"waypoints": [{"x": 0, "z": 0, "speed": 80}, {"x": 300, "z": 400}, {"x": 300, "z": 900, "speed": 150}]})";
  auto path = make_path(file.string(), 120, 5);
  EXPECT_NEAR(path.length(), 1000, 1e-9);
  EXPECT_EQ(path.at(100).speed, 80);
  EXPECT_EQ(path.at(600).speed, 80);  // the second waypoint inherits
  auto bad = dir / "bad.json";
  std::ofstream(bad) << R"({"waypoints": [{"x": 0}]})";
  EXPECT_THROW(make_path(bad.string(), 100, 5), funphase::InputError);
  EXPECT_THROW(make_path("spiral", 100, 5), funphase::Error);
  EXPECT_THROW(make_path("line", -1, 5), funphase::Error);
}

TEST(FollowingError, TimedTargetSeesACharacterThatStandsStill) {
  // A clip that walks +Z at its own speed follows a line at that speed; the
  // same clip frozen on its first frame is on the path too (distance to the
  // path stays small) but the timed target walks away from it at v:
  // mean over frames k of v·k/fps = v·(T−1)/(2·fps) for T frames.
  auto clip = walk(0.0);
  const int64_t T = clip.num_frames();
  auto f = clip_features(clip);
  const double x0 = f.origin[0][0].item<double>(), z0 = f.origin[0][1].item<double>();
  const double walked = std::hypot(f.origin[T - 1][0].item<double>() - x0, f.origin[T - 1][1].item<double>() - z0);
  const double v = walked / ((T - 1) / clip.fps);
  // A line from where the clip starts, along +Z.
  ControlPath path({{x0, z0, v}, {x0, z0 + 2 * walked, v}}, false);
  auto moving = following_error(clip, path);
  EXPECT_LT(moving.mean_target_distance_cm, 15.0);

  auto still = clip;
  still.rotations = clip.rotations.narrow(0, 0, 1).expand_as(clip.rotations).contiguous();
  still.root_positions = clip.root_positions.narrow(0, 0, 1).expand_as(clip.root_positions).contiguous();
  auto e = following_error(still, path);
  EXPECT_LT(e.mean_distance_cm, 10.0);
  EXPECT_NEAR(e.travelled_cm, 0.0, 1e-6);
  EXPECT_NEAR(e.mean_target_distance_cm, v * (T - 1) / (2 * clip.fps), 1.0);
  EXPECT_GT(e.mean_target_distance_cm, 5 * moving.mean_target_distance_cm);
}

}  // namespace
