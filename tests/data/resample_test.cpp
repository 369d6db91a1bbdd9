#include "funphase/data/resample.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "data/data_test_util.h"
#include "support/test_paths.h"
#include "funphase/core/error.h"
#include "funphase/motion/rotation.h"

using namespace funphase;
using namespace funphase::testing;

namespace {

// Rotation about a fixed tilted axis at `omega` rad/s: q(t) = (cos(wt/2), sin(wt/2) * axis).
torch::Tensor spinning(const torch::Tensor& seconds, double omega) {
  const double n = std::sqrt(1.0 + 4.0 + 9.0);
  torch::Tensor half = seconds * (omega / 2);
  return torch::stack({half.cos(), half.sin() * (1 / n), half.sin() * (2 / n), half.sin() * (3 / n)}, -1);
}

}  // namespace

TEST(Resample, RejectsBadFps) {
  data::Clip clip = walking_clip("w", 10, 4, 0.3, 2.0);
  EXPECT_THROW(data::resample(clip, 0.0), Error);
  EXPECT_THROW(data::resample(clip, -30.0), Error);
  EXPECT_THROW(data::resample(clip, std::nan("")), Error);
}

TEST(Resample, TheResultIsBoundedInFramesTimesJointsBeforeAllocating) {
  // 2 frames at 30 fps to 3,000,000 fps: 100,001 frames, fine for one joint;
  // for 1,000 joints 100 M joint-frames, over the 20 M that a BVH file may hold.
  EXPECT_EQ(data::resample_grid(2, 1, 30.0, 3e6, "x.bvh").size(), 100001);
  try {
    data::resample_grid(2, 1000, 30.0, 3e6, "x.bvh");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("x.bvh: resampling 2 frames of 1000 joints"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("over the limit of 20000000 joint-frames"), std::string::npos) << e.what();
  }
}

TEST(Resample, SameFpsIsIdentity) {
  data::Clip clip = walking_clip("w", 37, 5, 0.7, 3.0);
  data::Clip same = data::resample(clip, clip.fps);
  EXPECT_TRUE(torch::equal(same.rotations, clip.rotations));
  EXPECT_TRUE(torch::equal(same.root_positions, clip.root_positions));
  EXPECT_DOUBLE_EQ(same.fps, clip.fps);
}

TEST(Resample, UpAndDownReturnsTheOriginalExactly) {
  data::Clip clip = walking_clip("w", 31, 5, -1.2, 4.0, 30.0);
  data::Clip up = data::resample(clip, 60.0);
  EXPECT_EQ(up.num_frames(), 2 * 31 - 1);
  EXPECT_DOUBLE_EQ(up.fps, 60.0);
  // Every other 60 fps frame is an original frame.
  EXPECT_TRUE(torch::equal(up.rotations.slice(0, 0, up.num_frames(), 2), clip.rotations));
  data::Clip back = data::resample(up, 30.0);
  EXPECT_EQ(back.num_frames(), 31);
  EXPECT_TRUE(torch::equal(back.rotations, clip.rotations));
  EXPECT_TRUE(torch::equal(back.root_positions, clip.root_positions));
}

TEST(Resample, ConstantAngularVelocityLandsOnTheAnalyticRotation) {
  // 30 fps samples of a steady spin (1.5 rad/s) and a steady root velocity, resampled to 45 fps:
  // frames between the originals must be the rotation at their exact time.
  const int64_t frames = 40;
  const double omega = 1.5;
  data::Clip clip = walking_clip("spin", frames, 3, 0.0, 0.0, 30.0);
  torch::Tensor t = torch::arange(frames, torch::kFloat64) / 30.0;
  clip.rotations = clip.rotations.clone();
  clip.rotations.select(1, 1).copy_(spinning(t, omega));
  clip.root_positions = torch::stack({t * 100, t * 0 + 90, t * -50}, -1).to(torch::kFloat32);

  data::Clip fine = data::resample(clip, 45.0);
  // Last original time 39/30 = 1.3 s holds 58.5 frames at 45 fps: frames 0..58.
  ASSERT_EQ(fine.num_frames(), 59);
  torch::Tensor t45 = torch::arange(59, torch::kFloat64) / 45.0;
  torch::Tensor expected = spinning(t45, omega);
  torch::Tensor got = fine.rotations.select(1, 1).to(torch::kFloat64);
  // q and -q are the same rotation: compare |dot|.
  torch::Tensor dot = (got * expected).sum(-1).abs();
  EXPECT_GT(dot.min().item<double>(), 1 - 1e-6);
  torch::Tensor root = torch::stack({t45 * 100, t45 * 0 + 90, t45 * -50}, -1);
  EXPECT_TRUE(torch::allclose(fine.root_positions.to(torch::kFloat64), root, 0, 1e-3));
}

TEST(Resample, SlerpTakesTheShortWay) {
  // Consecutive samples stored with opposite signs must not swing through 360 degrees.
  data::Clip clip = walking_clip("flip", 2, 3, 0.0, 0.0, 10.0);
  clip.rotations = clip.rotations.clone();
  const double a = 0.2;
  clip.rotations[0][1] = torch::tensor({std::cos(a / 2), std::sin(a / 2), 0.0, 0.0});
  clip.rotations[1][1] = -torch::tensor({std::cos(3 * a / 2), std::sin(3 * a / 2), 0.0, 0.0});
  data::Clip fine = data::resample(clip, 20.0);
  ASSERT_EQ(fine.num_frames(), 3);
  torch::Tensor mid = fine.rotations[1][1].to(torch::kFloat64);
  double angle = 2 * std::atan2(std::abs(mid[1].item<double>()), std::abs(mid[0].item<double>()));
  EXPECT_NEAR(angle, 2 * a, 1e-5);
}

namespace {

// What play_at_speeds promises each span: the clip cut at the span, resampled
// to clip.fps / speed, its first `frames` frames; the path the dataset took
// for each re-timed window before play_at_speeds (resample's operations,
// shared with play_at_speeds since, are the same as then).
data::Clip played_alone(const data::PlayedSpan& span) {
  const data::Clip& clip = *span.clip;
  const double last = static_cast<double>(span.start) + static_cast<double>(span.frames - 1) * span.speed;
  const int64_t end = std::min<int64_t>(clip.num_frames(), static_cast<int64_t>(std::floor(last)) + 2);
  return data::cut(data::resample(data::cut(clip, span.start, end), clip.fps / span.speed), 0, span.frames);
}

// A clip of random unit quaternions, so that SLERP takes its spherical
// branch, and the shorter way round, between most frames.
data::Clip tumbling_clip(const std::string& name, int64_t frames, int64_t joints, double fps) {
  data::Clip clip = walking_clip(name, frames, joints, 0.4, 2.0, fps);
  torch::manual_seed(3);
  torch::Tensor q = torch::randn({frames, joints, 4}, torch::kFloat64);
  clip.rotations = (q / q.norm(2, -1, true)).to(torch::kFloat32);
  return clip;
}

}  // namespace

TEST(PlayAtSpeeds, EverySpanIsItsClipResampledAloneToTheBit) {
  const data::Clip walk = walking_clip("walk", 40, 5, 0.7, 3.0, 30.0);
  const data::Clip tumble = tumbling_clip("tumble", 50, 5, 60.0);
  const int64_t frames = 12;
  std::vector<data::PlayedSpan> spans = {
      {&walk, 0, frames, 1.0},                          // on the frames: copies
      {&walk, 5, frames, 0.7},  {&tumble, 3, frames, 1.3},
      {&tumble, 50 - 1 - 22, frames, 2.0},              // its last frame is the clip's last
      {&walk, 40 - 1 - 33, frames, 3.0},                // the same for the other clip
      // What at_speed gives a clip barely long enough: (T - 1) / (F - 1), whose
      // last frame lands on the clip's last only by the grid's snapping.
      {&tumble, 0, frames, 49.0 / 11}, {&walk, 0, frames, 39.0 / 11},
  };
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> speed(0.5, 1.5);
  for (int i = 0; i < 24; ++i) {
    const data::Clip* clip = i % 2 ? &walk : &tumble;
    const double s = speed(rng);
    const auto latest = static_cast<int64_t>(std::floor(clip->num_frames() - 1 - (frames - 1) * s));
    spans.push_back({clip, std::uniform_int_distribution<int64_t>(0, latest)(rng), frames, s});
  }
  const data::PlayedFrames together = data::play_at_speeds(spans);
  ASSERT_EQ(together.rotations.sizes(), (std::vector<int64_t>{static_cast<int64_t>(spans.size()), frames, 5, 4}));
  ASSERT_EQ(together.root_positions.sizes(), (std::vector<int64_t>{static_cast<int64_t>(spans.size()), frames, 3}));
  EXPECT_EQ(together.rotations.scalar_type(), torch::kFloat32);
  for (size_t i = 0; i < spans.size(); ++i) {
    SCOPED_TRACE("span " + std::to_string(i));
    const data::Clip alone = played_alone(spans[i]);
    EXPECT_TRUE(torch::equal(together.rotations[static_cast<int64_t>(i)], alone.rotations));
    EXPECT_TRUE(torch::equal(together.root_positions[static_cast<int64_t>(i)], alone.root_positions));
  }
  // Speed 1 from frame 0: the clip's own frames.
  EXPECT_TRUE(torch::equal(together.rotations[0], walk.rotations.narrow(0, 0, frames)));
  // One frame a span: its start frame, whatever the speed.
  const data::PlayedFrames single = data::play_at_speeds({{&walk, 7, 1, 0.8}, {&tumble, 49, 1, 1.3}});
  EXPECT_TRUE(torch::equal(single.rotations[0][0], walk.rotations[7]));
  EXPECT_TRUE(torch::equal(single.rotations[1][0], tumble.rotations[49]));
  EXPECT_TRUE(torch::equal(single.root_positions[1][0], tumble.root_positions[49]));
}

TEST(PlayAtSpeeds, RejectsSpansOutsideTheirClipOrOfUnequalShape) {
  const data::Clip walk = walking_clip("walk", 40, 5, 0.7, 3.0);
  const data::Clip other = walking_clip("other", 40, 4, 0.7, 3.0);
  const auto message = [](std::vector<data::PlayedSpan> spans) {
    return error_message([&] { data::play_at_speeds(spans); });
  };
  const auto says = [&](std::vector<data::PlayedSpan> spans, const std::string& text) {
    const std::string m = message(spans);
    EXPECT_NE(m.find(text), std::string::npos) << m;
  };
  // 12 frames 3.5 apart from frame 1 end at 39.5, past frame 39.
  says({{&walk, 1, 12, 3.5}}, "span 0 of clip 'walk': frames [1, 39.5] are not inside its 40 frames");
  // Just past the end, by more than the tolerance: the digits show it.
  says({{&walk, 0, 12, 39.0 / 11 + 1e-8}}, "frames [0, 39.00000011]");
  says({{&walk, 0, 12, 1.0}, {&walk, -1, 12, 1.0}}, "span 1 of clip 'walk': frames [-1");
  says({{&walk, 0, 12, 0.0}}, "speed 0 must be finite and > 0");
  says({{&walk, 0, 12, std::nan("")}}, "must be finite and > 0");
  says({{&walk, 0, 12, std::numeric_limits<double>::infinity()}}, "must be finite and > 0");
  says({{&walk, 0, 0, 1.0}}, "span 0 of clip 'walk': 0 frames (>= 1 expected)");
  says({{&walk, 0, -1, 1.0}}, "span 0 of clip 'walk': -1 frames (>= 1 expected)");
  // Inside the clip by 1e-9 of its frames but not of the result's (speed 0.25):
  // the grid's own tolerance decides.
  says({{&walk, 0, 157, 0.25 + 0.9e-9 / 156}}, "from frame 0 run past its end");
  says({{&walk, 0, 12, 1.0}, {&walk, 0, 11, 1.0}}, "span 1 of clip 'walk': 11 frames, span 0 12");
  says({{&walk, 0, 12, 1.0}, {&other, 0, 12, 1.0}}, "span 1 of clip 'other': 4 joints, span 0's clip 'walk' 5");
  says({}, "no spans");
  says({{nullptr, 0, 12, 1.0}}, "span 0 has no clip");
  // A speed so low that the result would pass resample_grid's frame limit.
  says({{&walk, 0, 2, 1e-7}}, "over the limit");
}

TEST(Cut, KeepsHalfOpenRange) {
  data::Clip clip = walking_clip("w", 20, 4, 0.0, 1.0);
  data::Clip part = data::cut(clip, 5, 12);
  EXPECT_EQ(part.num_frames(), 7);
  EXPECT_TRUE(torch::equal(part.rotations, clip.rotations.slice(0, 5, 12)));
  EXPECT_TRUE(torch::equal(part.root_positions, clip.root_positions.slice(0, 5, 12)));
}

TEST(Cut, RejectsBadRanges) {
  data::Clip clip = walking_clip("w", 20, 4, 0.0, 1.0);
  EXPECT_THROW(data::cut(clip, -1, 5), Error);
  EXPECT_THROW(data::cut(clip, 5, 5), Error);
  EXPECT_THROW(data::cut(clip, 8, 3), Error);
  EXPECT_THROW(data::cut(clip, 0, 21), Error);
  try {
    data::cut(clip, 0, 21);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'w'"), std::string::npos);
  }
}
