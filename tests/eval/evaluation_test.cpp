// The evaluation loop with methods whose answers are known: a perfect
// reconstruction, one that lifts the whole body by a fixed height, one that
// sinks it, one whose errors differ clip by clip (the per-clip table); clip
// selection common to every run's split; the tables.
#include <algorithm>
#include <cmath>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"
#include "funphase/eval/evaluation.h"
#include "funphase/motion/rotation.h"
#include "support/test_support.h"

namespace funphase::eval {
namespace {

// The first joint that is no joint's parent.
int64_t leaf_joint(const motion::Skeleton& skeleton) {
  for (int64_t j = 0; j < skeleton.num_joints(); ++j) {
    if (std::find(skeleton.parents.begin(), skeleton.parents.end(), j) == skeleton.parents.end()) return j;
  }
  ADD_FAILURE() << "a skeleton without a leaf";
  return 0;
}

// Reconstructs by copying the clip, its root moved up by `lift` cm; the
// split is given.
class FakeMethod : public Method {
 public:
  FakeMethod(std::string name, double lift, std::vector<data::Split> splits)
      : name_(std::move(name)), lift_(lift), splits_(std::move(splits)), dir_("/runs/" + name_) {}
  std::string name() const override { return name_; }
  int64_t channels() const override { return 8; }
  int64_t code_numbers() const override { return 4 * channels(); }
  const std::filesystem::path& run_dir() const override { return dir_; }
  std::vector<data::Split> split_of(const std::vector<data::Clip>& clips) const override {
    EXPECT_EQ(clips.size(), splits_.size());
    return splits_;
  }
  const data::DatasetOptions& dataset_options() const override { return options; }
  data::Clip reconstruct(const data::Clip& clip) override {
    data::Clip out = clip;
    out.root_positions = clip.root_positions.clone();
    auto own = lift_by_clip.find(clip.name);
    out.root_positions.select(1, 1).add_(static_cast<float>(own == lift_by_clip.end() ? lift_ : own->second));
    auto turn = turn_leaf_by_clip.find(clip.name);
    if (turn != turn_leaf_by_clip.end()) {
      // A joint without children: its turn moves no joint, so positions keep their error.
      const int64_t leaf = leaf_joint(clip.skeleton);
      const double half = turn->second / 2;
      auto r = torch::tensor({std::cos(half), 0.0, std::sin(half), 0.0}, torch::kFloat32);
      out.rotations = clip.rotations.clone();
      const auto turned = motion::quat_multiply(clip.rotations.select(1, leaf), r.expand({clip.num_frames(), 4}));
      out.rotations.select(1, leaf).copy_(turned);
    }
    ++calls;
    return out;
  }
  nlohmann::json describe() const override { return {{"dir", dir_.string()}, {"label", label()}}; }
  int calls = 0;
  data::DatasetOptions options;
  std::map<std::string, double> lift_by_clip;       // clip name -> its own lift (cm) instead of `lift`
  std::map<std::string, double> turn_leaf_by_clip;  // clip name -> a turn (rad) of its first leaf joint

 private:
  std::string name_;
  double lift_;
  std::vector<data::Split> splits_;
  std::filesystem::path dir_;
};

std::vector<data::Clip> walks() {
  std::vector<data::Clip> clips;
  const auto& styles = data::default_gait_styles();
  for (size_t i = 0; i < 3; ++i) {
    clips.push_back(data::synthesize_gait(styles[i % 2], 2.0, 30.0, i));
    clips.back().name = "clip" + std::to_string(i);
  }
  return clips;
}

using S = data::Split;

TEST(Evaluation, ClipsAreCutInTimeAsTheRunsWere) {
  FakeMethod a("A", 0, {}), b("B", 0, {});
  auto clips = walks();
  EXPECT_EQ(data::split_clips_in_time(clips, runs_cut({&a, &b})).size(), 3u);  // split by clip: unchanged
  a.options.split_in_time = b.options.split_in_time = true;
  auto parts = data::split_clips_in_time(clips, runs_cut({&a, &b}));
  ASSERT_EQ(parts.size(), 9u);
  EXPECT_EQ(parts[2].name, "clip0#test");
  EXPECT_EQ(parts[2].num_frames(), std::llround(0.1 * clips[0].num_frames()));
  b.options.test_fraction = 0.2;  // other test frames
  EXPECT_THROW(runs_cut({&a, &b}), Error);
  b.options = {};  // split by clip
  EXPECT_THROW(runs_cut({&a, &b}), Error);
}

TEST(Evaluation, CommonClipsAreHeldOutByEveryRun) {
  auto clips = walks();
  FakeMethod a("A", 0, {S::Test, S::Test, S::Train}), b("B", 0, {S::Train, S::Test, S::Test});
  EXPECT_EQ(common_clips({&a}, clips, S::Test, 0), (std::vector<int64_t>{0, 1}));
  EXPECT_EQ(common_clips({&a, &b}, clips, S::Test, 0), (std::vector<int64_t>{1}));
  FakeMethod c("C", 0, {S::Test, S::Test, S::Test});
  EXPECT_EQ(common_clips({&c}, clips, S::Test, 2), (std::vector<int64_t>{0, 1}));
  FakeMethod d("D", 0, {S::Val, S::Val, S::Val});
  try {
    common_clips({&a, &d}, clips, S::Test, 0);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/runs/D"), std::string::npos) << e.what();
  }
}

TEST(Evaluation, KnownReconstructionErrorsAndTables) {
  auto clips = walks();
  const std::vector<S> all_test{S::Test, S::Test, S::Test};
  FakeMethod perfect("Perfect", 0.0, all_test), lifted("Lifted", 2.0, all_test), sunk("Sunk", -4.0, all_test);
  EvalOptions options;
  options.inbetween = false;
  auto selected = common_clips({&perfect, &lifted, &sunk}, clips, S::Test, 0);
  int progress_calls = 0;
  auto r = evaluate({&perfect, &lifted, &sunk}, clips, selected, options,
                    [&](const std::string&, int64_t, int64_t) { ++progress_calls; });
  EXPECT_GT(progress_calls, 0);
  EXPECT_EQ(perfect.calls, 3);
  ASSERT_EQ(r.reconstruction.size(), 3u);
  EXPECT_EQ(r.reconstruction[0].label, "Perfect-8C");
  const auto& p = r.reconstruction[0].values;
  EXPECT_NEAR(p.at("position_cm"), 0.0, 1e-9);
  EXPECT_NEAR(p.at("rotation_rad"), 0.0, 1e-6);
  EXPECT_NEAR(p.at("npss"), 0.0, 1e-12);
  // A perfect reconstruction has the ground truth's physical metrics.
  for (const char* m : {"foot_sliding", "foot_skate", "penetration_cm", "acl", "coherence"}) {
    EXPECT_NEAR(p.at(m), r.ground_truth.values.at(m), 1e-9) << m;
  }
  EXPECT_EQ(r.ground_truth.values.count("position_cm"), 0u);
  EXPECT_NEAR(r.ground_truth.values.at("penetration_cm"), 0.0, 1e-12);  // the ground is its lowest foot
  // Lifting the body by 2 cm: every joint 2 cm off, rotations and spectra unchanged, nothing below ground.
  const auto& l = r.reconstruction[1].values;
  EXPECT_NEAR(l.at("position_cm"), 2.0, 1e-4);
  EXPECT_NEAR(l.at("rotation_rad"), 0.0, 1e-6);
  EXPECT_NEAR(l.at("penetration_cm"), 0.0, 1e-12);
  EXPECT_NEAR(l.at("acl"), r.ground_truth.values.at("acl"), 1e-6);
  // Sinking by 4 cm: every foot-frame 4 cm lower than the truth, so at least
  // the frames that touched the truth's ground are below it.
  const auto& s = r.reconstruction[2].values;
  EXPECT_NEAR(s.at("position_cm"), 4.0, 1e-4);
  EXPECT_GT(s.at("penetration_cm"), 0.0);
  EXPECT_LE(s.at("penetration_cm"), 4.0 + 1e-9);
  EXPECT_EQ(r.clips.size(), 3u);
  EXPECT_EQ(r.frames, 3 * clips[0].num_frames());

  auto md = results_markdown(r, "# title\n\n");
  EXPECT_NE(md.find("| Method | Position (cm) ↓ | Orientation (rad) ↓ | NPSS ↓ | Sliding ↓ | Penetration (cm) ↓ | "
                    "ACL (m/s^2) ↓ |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| Lifted-8C | 2.00 | 0.000 | 0.000 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Ground truth | — | — | — |"), std::string::npos) << md;
  auto j = results_json(r);
  EXPECT_EQ(j["reconstruction"][1]["label"], "Lifted-8C");
  EXPECT_EQ(j["reconstruction"][1]["code_numbers"], 32);
  EXPECT_EQ(j["ground_truth"].count("code_numbers"), 0u);
  EXPECT_NE(md.find("Numbers per window in each code: Perfect-8C 32, Lifted-8C 32, Sunk-8C 32."), std::string::npos)
      << md;
  EXPECT_NEAR(j["reconstruction"][1]["values"]["position_cm"].get<double>(), 2.0, 1e-4);
  EXPECT_EQ(j["metrics"].size(), 8u);
}

TEST(Evaluation, PerClipErrorsNameTheClipsThatCarryTheMean) {
  auto clips = walks();
  // A longer third clip: Table 1 weighs each clip by its frames (× joints).
  clips[2] = data::synthesize_gait(data::default_gait_styles()[0], 3.0, 30.0, 2);
  clips[2].name = "clip2";
  const std::vector<S> all_test{S::Test, S::Test, S::Test};
  FakeMethod perfect("Perfect", 0.0, all_test), uneven("Uneven", 0.0, all_test);
  uneven.lift_by_clip = {{"clip0", 1.0}, {"clip1", 2.0}, {"clip2", 6.0}};
  uneven.turn_leaf_by_clip = {{"clip1", 0.6}};
  EvalOptions options;
  options.inbetween = false;
  options.superres = false;
  auto r = evaluate({&perfect, &uneven}, clips, common_clips({&perfect, &uneven}, clips, S::Test, 0), options);
  ASSERT_EQ(r.clips, (std::vector<std::string>{"clip0", "clip1", "clip2"}));
  ASSERT_EQ(r.clip_frames, (std::vector<int64_t>{60, 60, 90}));
  const auto& row = r.reconstruction[1];
  const auto& position = row.per_clip.at("position_cm");
  const auto& rotation = row.per_clip.at("rotation_rad");
  ASSERT_EQ(position.size(), 3u);
  ASSERT_EQ(rotation.size(), 3u);
  EXPECT_NEAR(position[0], 1.0, 1e-4);
  EXPECT_NEAR(position[1], 2.0, 1e-4);  // the leaf's turn moves no joint
  EXPECT_NEAR(position[2], 6.0, 1e-4);
  // One joint of J turned by 0.6 rad on every frame of clip1 alone.
  const double joints = static_cast<double>(clips[1].skeleton.num_joints());
  EXPECT_NEAR(rotation[0], 0.0, 1e-6);
  EXPECT_NEAR(rotation[1], 0.6 / joints, 1e-5);
  EXPECT_NEAR(rotation[2], 0.0, 1e-6);
  // Table 1's values are the frame-weighted means: (60·1 + 60·2 + 90·6) / 210.
  EXPECT_NEAR(row.values.at("position_cm"), (60 * 1.0 + 60 * 2.0 + 90 * 6.0) / 210, 1e-4);
  EXPECT_NEAR(row.values.at("rotation_rad"), 60 * 0.6 / joints / 210, 1e-5);
  for (double v : r.reconstruction[0].per_clip.at("position_cm")) EXPECT_NEAR(v, 0.0, 1e-9);
  EXPECT_TRUE(r.ground_truth.per_clip.empty());

  const auto md = results_markdown(r, "");
  EXPECT_NE(md.find("| Clip | Frames | Perfect-8C | Uneven-8C |"), std::string::npos) << md;
  EXPECT_NE(md.find("| clip2 | 90 | 0.00 | 6.00 |"), std::string::npos) << md;
  const auto j = results_json(r);
  EXPECT_NEAR(j["reconstruction"][1]["per_clip"]["position_cm"][2].get<double>(), 6.0, 1e-4);
  EXPECT_NEAR(j["reconstruction"][1]["per_clip"]["rotation_rad"][1].get<double>(), 0.6 / joints, 1e-5);
  EXPECT_EQ(j["clip_frames"], nlohmann::json({60, 60, 90}));
  EXPECT_EQ(j["ground_truth"].count("per_clip"), 0u);
}

}  // namespace
}  // namespace funphase::eval
