// Known answers of the synthetic gaits: frequencies, phases, shapes, ground
// contact and determinism (docs/synthetic.md lists what each test checks).
#include "funphase/data/synthetic.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

using namespace funphase;
using namespace funphase::data;

namespace {

// Flexion of a joint (forward swing of a limb pointing down is a negative X
// rotation in the skeleton's ZXY order) over all frames, float64 [T].
torch::Tensor flexion(const Clip& clip, const std::string& joint) {
  const int64_t j = clip.skeleton.index_of(joint);
  EXPECT_GE(j, 0) << joint;
  torch::Tensor local = motion::quat_to_matrix(clip.rotations.select(1, j).to(torch::kFloat64));
  return -motion::matrix_to_euler(local, "ZXY").select(-1, 1);
}

// Frequency (Hz) of the strongest non-DC bin of a real signal [T].
double dominant_frequency(const torch::Tensor& signal, double fps) {
  torch::Tensor centred = signal.to(torch::kFloat64) - signal.to(torch::kFloat64).mean();
  torch::Tensor power = torch::fft::rfft(centred).abs();
  power[0] = 0.0;
  const int64_t bin = power.argmax().item<int64_t>();
  return static_cast<double>(bin) * fps / static_cast<double>(signal.size(0));
}

double correlation(const torch::Tensor& a, const torch::Tensor& b) {
  torch::Tensor x = a - a.mean();
  torch::Tensor y = b - b.mean();
  return ((x * y).sum() / (x.norm() * y.norm())).item<double>();
}

motion::FkResult fk_of(const Clip& clip) {
  return motion::forward_kinematics(motion::quat_to_matrix(clip.rotations.to(torch::kFloat64)),
                                    clip.root_positions.to(torch::kFloat64), clip.skeleton);
}

// Phase (radians) of b's component at frequency f minus a's, in (-pi, pi].
double phase_difference(const torch::Tensor& a, const torch::Tensor& b, double fps, double f) {
  auto phase = [&](const torch::Tensor& x) {
    torch::Tensor t = torch::arange(x.size(0), torch::kFloat64) * (2.0 * M_PI * f / fps);
    torch::Tensor centred = x - x.mean();
    return std::atan2(-(centred * torch::sin(t)).sum().item<double>(), (centred * torch::cos(t)).sum().item<double>());
  };
  return std::remainder(phase(b) - phase(a), 2.0 * M_PI);
}

double stride_label(const Clip& clip) { return std::stod(clip.labels.at("stride_hz")); }

constexpr double kSeconds = 8.0;
constexpr double kFps = 60.0;

}  // namespace

TEST(SyntheticStyles, RejectsBadValues) {
  GaitStyle good = default_gait_styles().front();
  {
    GaitStyle s = good;
    s.stride_hz = 0.0;
    EXPECT_THROW(validate_gait_style(s), Error);
  }
  {
    GaitStyle s = good;
    s.speed_cm_s = std::nan("");
    EXPECT_THROW(validate_gait_style(s), Error);
  }
  {
    GaitStyle s = good;
    s.duty_factor = 0.95;
    EXPECT_THROW(validate_gait_style(s), Error);
  }
  {
    GaitStyle s = good;
    s.bounce_cm = -1.0;
    EXPECT_THROW(validate_gait_style(s), Error);
  }
  {
    GaitStyle s = good;
    s.name = "two words";
    EXPECT_THROW(validate_gait_style(s), Error);
  }
  {
    GaitStyle s = good;
    s.name = "";
    EXPECT_THROW(validate_gait_style(s), Error);
  }
  EXPECT_NO_THROW(validate_gait_style(good));
}

TEST(SyntheticStyles, DefaultStylesAreValidAndClearlyDifferent) {
  const auto& styles = default_gait_styles();
  ASSERT_GE(styles.size(), 4u);
  std::set<std::string> names;
  for (const auto& s : styles) {
    EXPECT_NO_THROW(validate_gait_style(s));
    names.insert(s.name);
  }
  EXPECT_EQ(names.size(), styles.size());
  // Jittered ranges must not overlap: neighbouring frequencies differ by
  // more than the ratio (1 + j) / (1 - j) at the default 5 % jitter.
  const double jitter = SyntheticOptions{}.frequency_jitter;
  for (size_t a = 0; a < styles.size(); ++a) {
    for (size_t b = a + 1; b < styles.size(); ++b) {
      const double ratio = std::max(styles[a].stride_hz, styles[b].stride_hz) /
                           std::min(styles[a].stride_hz, styles[b].stride_hz);
      EXPECT_GT(ratio, (1 + jitter) / (1 - jitter)) << styles[a].name << " vs " << styles[b].name;
    }
  }
}

TEST(SyntheticSkeleton, ValidHumanBipedWithOneFootPerSide) {
  const motion::Skeleton s = synthetic_biped();
  EXPECT_NO_THROW(s.validate());
  EXPECT_GE(s.num_joints(), 19);
  EXPECT_LE(s.num_joints(), 22);
  for (const char* name : {"Hips", "Spine", "Chest", "Neck", "Head", "LeftShoulder", "LeftArm", "LeftForeArm",
                           "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "LeftUpLeg",
                           "LeftLeg", "LeftFoot", "LeftToe", "RightUpLeg", "RightLeg", "RightFoot", "RightToe"}) {
    EXPECT_GE(s.index_of(name), 0) << name;
  }
  EXPECT_EQ(s.index_of("Hips"), 0);
  for (const auto& order : s.euler_orders) EXPECT_EQ(order, "ZXY");
  const auto feet = motion::find_foot_joints(s);
  ASSERT_EQ(feet.size(), 2u);
  std::set<std::string> foot_names{s.names[feet[0]], s.names[feet[1]]};
  EXPECT_EQ(foot_names, (std::set<std::string>{"LeftToe", "RightToe"}));
  for (const char* leaf : {"Head", "LeftHand", "RightHand", "LeftToe", "RightToe"}) {
    EXPECT_EQ(s.end_sites[s.index_of(leaf)].size(), 1u) << leaf;
  }
  // Rest pose: the toes touch y = 0 with the hips at their documented
  // height, the left leg is on +X and the head is the highest joint.
  const int64_t joints = s.num_joints();
  torch::Tensor identity = torch::eye(3, torch::kFloat64).expand({joints, 3, 3});
  torch::Tensor root = torch::tensor({0.0, synthetic_hip_height_cm(), 0.0}, torch::kFloat64);
  torch::Tensor p = motion::forward_kinematics(identity, root, s).positions;
  EXPECT_NEAR(p[s.index_of("LeftToe")][1].item<double>(), 0.0, 1e-9);
  EXPECT_NEAR(p[s.index_of("RightToe")][1].item<double>(), 0.0, 1e-9);
  EXPECT_GT(p[s.index_of("LeftUpLeg")][0].item<double>(), 0.0);
  EXPECT_LT(p[s.index_of("RightUpLeg")][0].item<double>(), 0.0);
  EXPECT_EQ(p.select(1, 1).argmax().item<int64_t>(), s.index_of("Head"));
}

TEST(SyntheticGait, RejectsBadArguments) {
  const GaitStyle walk = default_gait_styles().front();
  EXPECT_THROW(synthesize_gait(walk, 0.0, kFps, 1), Error);
  EXPECT_THROW(synthesize_gait(walk, -1.0, kFps, 1), Error);
  EXPECT_THROW(synthesize_gait(walk, 1.0, std::nan(""), 1), Error);
  EXPECT_THROW(synthesize_gait(walk, 0.01, 60.0, 1), Error);  // one frame
  EXPECT_THROW(synthesize_gait(walk, 1.0, 60.0, 1, INFINITY), Error);
  GaitStyle bad = walk;
  bad.stride_hz = -1.0;
  EXPECT_THROW(synthesize_gait(bad, 1.0, kFps, 1), Error);
  {
    SyntheticOptions o;
    o.clips_per_style = 0;
    EXPECT_THROW(synthetic_dataset(o), Error);
  }
  {
    SyntheticOptions o;
    o.frequency_jitter = 0.6;
    EXPECT_THROW(synthetic_dataset(o), Error);
  }
  {
    SyntheticOptions o;
    o.styles.clear();
    EXPECT_THROW(synthetic_dataset(o), Error);
  }
}

TEST(SyntheticGait, ShapeUnitQuaternionsAndLabels) {
  const GaitStyle walk = default_gait_styles().front();
  const Clip clip = synthesize_gait(walk, 3.3, 30.0, 7, 0.5);
  const int64_t joints = synthetic_biped().num_joints();
  EXPECT_EQ(clip.num_frames(), 99);  // round(3.3 * 30)
  EXPECT_EQ(clip.rotations.sizes(), (std::vector<int64_t>{99, joints, 4}));
  EXPECT_EQ(clip.root_positions.sizes(), (std::vector<int64_t>{99, 3}));
  EXPECT_EQ(clip.rotations.scalar_type(), torch::kFloat32);
  EXPECT_EQ(clip.fps, 30.0);
  EXPECT_TRUE(torch::isfinite(clip.rotations).all().item<bool>());
  EXPECT_LT((clip.rotations.norm(2, -1) - 1.0).abs().max().item<double>(), 1e-5);
  EXPECT_EQ(clip.labels.at("style"), "walk");
  EXPECT_EQ(stride_label(clip), walk.stride_hz);  // the label round-trips exactly
  EXPECT_EQ(std::stod(clip.labels.at("heading_rad")), 0.5);
  EXPECT_TRUE(clip.source.empty());
}

TEST(SyntheticGait, HipFlexionOscillatesAtStrideFrequency) {
  const double bin = 1.0 / kSeconds;
  for (const auto& style : default_gait_styles()) {
    const Clip clip = synthesize_gait(style, kSeconds, kFps, 3);
    EXPECT_NEAR(dominant_frequency(flexion(clip, "LeftUpLeg"), kFps), style.stride_hz, bin) << style.name;
    EXPECT_NEAR(dominant_frequency(flexion(clip, "RightUpLeg"), kFps), style.stride_hz, bin) << style.name;
  }
}

TEST(SyntheticGait, RootBouncesAtTwiceStrideFrequency) {
  const double bin = 1.0 / kSeconds;
  for (const auto& style : default_gait_styles()) {
    const Clip clip = synthesize_gait(style, kSeconds, kFps, 4, 1.0);
    torch::Tensor height = clip.root_positions.select(1, 1);
    EXPECT_NEAR(dominant_frequency(height, kFps), 2.0 * style.stride_hz, bin) << style.name;
    // Peak to peak is twice the amplitude (sampling loses a little).
    const double range = (height.max() - height.min()).item<double>();
    EXPECT_NEAR(range, 2.0 * style.bounce_cm, 0.05 * style.bounce_cm + 0.05) << style.name;
  }
}

TEST(SyntheticGait, LegsInAntiPhaseAndArmsOppositeToLegs) {
  for (const auto& style : default_gait_styles()) {
    const Clip clip = synthesize_gait(style, kSeconds, kFps, 5);
    const torch::Tensor left_hip = flexion(clip, "LeftUpLeg");
    const torch::Tensor right_hip = flexion(clip, "RightUpLeg");
    const double f = style.stride_hz;
    // The right leg repeats the left half a cycle later ...
    const auto half = static_cast<int64_t>(std::round(kFps / f / 2.0));
    EXPECT_GT(correlation(left_hip.slice(0, 0, -half), right_hip.slice(0, half)), 0.99) << style.name;
    // ... so their fundamentals are pi apart, and each arm swings opposite
    // to the leg of its side.
    EXPECT_NEAR(std::abs(phase_difference(left_hip, right_hip, kFps, f)), M_PI, 0.1) << style.name;
    EXPECT_NEAR(std::abs(phase_difference(left_hip, flexion(clip, "LeftArm"), kFps, f)), M_PI, 0.2) << style.name;
    EXPECT_NEAR(std::abs(phase_difference(right_hip, flexion(clip, "RightArm"), kFps, f)), M_PI, 0.2) << style.name;
  }
  // With feet planted for 60 % of a cycle the hip angle is not a pure
  // sinusoid; for the walk it is close enough that the plain correlation of
  // the two hips is strongly negative.
  const Clip walk = synthesize_gait(default_gait_styles().front(), kSeconds, kFps, 5);
  EXPECT_LT(correlation(flexion(walk, "LeftUpLeg"), flexion(walk, "RightUpLeg")), -0.9);
}

TEST(SyntheticGait, PlantedFeetDoNotSkate) {
  for (const auto& style : default_gait_styles()) {
    const Clip clip = synthesize_gait(style, kSeconds, kFps, 9, -1.2);
    const motion::FkResult fk = fk_of(clip);
    for (const char* toe : {"LeftToe", "RightToe"}) {
      torch::Tensor p = fk.positions.select(1, clip.skeleton.index_of(toe));
      torch::Tensor on_ground = (p.select(-1, 1) < 0.1);
      torch::Tensor both = on_ground.slice(0, 1) & on_ground.slice(0, 0, -1);
      torch::Tensor step = (p.slice(0, 1) - p.slice(0, 0, -1)).index({torch::indexing::Slice(), torch::tensor({0, 2})});
      torch::Tensor speed = step.norm(2, -1) * kFps;
      ASSERT_GT(both.sum().item<int64_t>(), 0) << style.name;
      // The root moves at speed_cm_s; a planted ball of the foot stays put.
      EXPECT_LT(speed.masked_select(both).max().item<double>(), 5.0) << style.name << " " << toe;
    }
  }
}

TEST(SyntheticGait, RootAdvancesAtSpeedAlongHeading) {
  for (const auto& style : default_gait_styles()) {
    for (double heading : {0.0, 2.0, -2.5}) {
      const Clip clip = synthesize_gait(style, kSeconds, kFps, 6, heading);
      torch::Tensor root = clip.root_positions.to(torch::kFloat64);
      torch::Tensor moved = root[-1] - root[0];
      const double along = moved[0].item<double>() * std::sin(heading) + moved[2].item<double>() * std::cos(heading);
      const double across = moved[0].item<double>() * std::cos(heading) - moved[2].item<double>() * std::sin(heading);
      const double expected = style.speed_cm_s * (clip.num_frames() - 1) / kFps;
      EXPECT_NEAR(along, expected, 0.05 * expected) << style.name << " heading " << heading;
      EXPECT_LT(std::abs(across), 2.0 * style.hip_sway_cm + 0.1) << style.name << " heading " << heading;
    }
  }
}

TEST(SyntheticGait, FeetReturnToTheGroundEveryCycle) {
  for (const auto& style : default_gait_styles()) {
    const Clip clip = synthesize_gait(style, kSeconds, kFps, 8, 0.7);
    const motion::FkResult fk = fk_of(clip);
    const auto cycle = static_cast<int64_t>(std::ceil(kFps / style.stride_hz));
    for (const char* toe : {"LeftToe", "RightToe"}) {
      torch::Tensor height = fk.positions.select(1, clip.skeleton.index_of(toe)).select(-1, 1);
      const double lowest = height.min().item<double>();
      // The lowest sole point of the clip is on y = 0: the ball of the foot
      // sits on the ground, never in it.
      EXPECT_GT(lowest, -0.5) << style.name << " " << toe;
      EXPECT_LT(lowest, 3.0) << style.name << " " << toe;
      for (int64_t start = 0; start + cycle <= clip.num_frames(); start += cycle) {
        const double cycle_low = height.slice(0, start, start + cycle).min().item<double>();
        EXPECT_LT(cycle_low - lowest, 3.0) << style.name << " " << toe << " cycle at frame " << start;
      }
    }
    // The swing foot clears the ground: each toe rises well above its lowest.
    torch::Tensor left = fk.positions.select(1, clip.skeleton.index_of("LeftToe")).select(-1, 1);
    EXPECT_GT((left.max() - left.min()).item<double>(), 2.0) << style.name;
  }
}

TEST(SyntheticGait, SeedDeterminesTheClip) {
  const GaitStyle style = default_gait_styles()[2];
  const Clip a = synthesize_gait(style, 2.0, kFps, 11);
  const Clip b = synthesize_gait(style, 2.0, kFps, 11);
  const Clip c = synthesize_gait(style, 2.0, kFps, 12);
  EXPECT_TRUE(torch::equal(a.rotations, b.rotations));
  EXPECT_TRUE(torch::equal(a.root_positions, b.root_positions));
  EXPECT_FALSE(torch::allclose(a.rotations, c.rotations));
  EXPECT_FALSE(torch::allclose(a.root_positions, c.root_positions));
}

TEST(SyntheticDataset, NamesLabelsAndKnownFrequencies) {
  SyntheticOptions options;
  options.clips_per_style = 2;
  options.seconds = kSeconds;
  options.seed = 42;
  const auto clips = synthetic_dataset(options);
  const auto& styles = default_gait_styles();
  ASSERT_EQ(clips.size(), 2 * styles.size());
  std::set<double> headings;
  for (size_t s = 0; s < styles.size(); ++s) {
    for (int64_t k = 0; k < 2; ++k) {
      const Clip& clip = clips[s * 2 + static_cast<size_t>(k)];
      EXPECT_EQ(clip.name, "synthetic_" + styles[s].name + "_" + std::to_string(k));
      EXPECT_EQ(clip.labels.at("style"), styles[s].name);
      EXPECT_EQ(clip.num_frames(), static_cast<int64_t>(std::round(kSeconds * options.fps)));
      const double truth = stride_label(clip);
      EXPECT_NE(truth, styles[s].stride_hz) << "jitter applied";
      EXPECT_LE(std::abs(truth / styles[s].stride_hz - 1.0), options.frequency_jitter + 1e-12);
      // The recorded answer is what the motion shows.
      EXPECT_NEAR(dominant_frequency(flexion(clip, "LeftUpLeg"), options.fps), truth, 1.0 / kSeconds) << clip.name;
      EXPECT_NEAR(dominant_frequency(clip.root_positions.select(1, 1), options.fps), 2.0 * truth, 1.0 / kSeconds)
          << clip.name;
      headings.insert(std::stod(clip.labels.at("heading_rad")));
    }
  }
  EXPECT_EQ(headings.size(), clips.size()) << "clips walk in different directions";
}

TEST(SyntheticDataset, DeterministicForASeed) {
  SyntheticOptions options;
  options.clips_per_style = 1;
  options.seconds = 1.0;
  const auto a = synthetic_dataset(options);
  const auto b = synthetic_dataset(options);
  options.seed = 1;
  const auto c = synthetic_dataset(options);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(torch::equal(a[i].rotations, b[i].rotations));
    EXPECT_EQ(a[i].labels, b[i].labels);
    EXPECT_NE(a[i].labels.at("stride_hz"), c[i].labels.at("stride_hz"));
    EXPECT_FALSE(torch::allclose(a[i].rotations, c[i].rotations));
  }
  // A longer list of clips per style keeps the earlier clips unchanged.
  options.seed = 0;
  options.clips_per_style = 2;
  const auto longer = synthetic_dataset(options);
  EXPECT_TRUE(torch::equal(longer[0].rotations, a[0].rotations));
  EXPECT_TRUE(torch::equal(longer[2].rotations, a[1].rotations));
}

TEST(SyntheticDataset, JitterOffGivesTheStylesExactly) {
  SyntheticOptions options;
  options.clips_per_style = 1;
  options.seconds = 1.0;
  options.frequency_jitter = 0.0;
  options.amplitude_jitter = 0.0;
  options.random_heading = false;
  const auto clips = synthetic_dataset(options);
  for (size_t s = 0; s < clips.size(); ++s) {
    EXPECT_EQ(stride_label(clips[s]), default_gait_styles()[s].stride_hz);
    EXPECT_EQ(std::stod(clips[s].labels.at("heading_rad")), 0.0);
  }
}
