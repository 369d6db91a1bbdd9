// Frame rates in the evaluation, with methods whose answers are known:
// Table 1 scored at the runs' own rate (the clips resampled to it), one rate
// for every run, the super-resolution table (clips at a multiple of that
// rate, decoded at their own: error on the runs' grid and between it, ACL),
// and --split all (every clip, no split reproduced).
#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/resample.h"
#include "funphase/data/synthetic.h"
#include "funphase/eval/evaluation.h"

namespace funphase::eval {
namespace {

// Works at `fps` (0: each clip's own rate); reconstructs by copying the clip
// with its root moved up by `lift` cm on every frame, or on the odd frames
// only. `any_rate`: it claims to decode at the clip's rate (FunPhase-like)
// rather than resample (DeepPhase-like). Every clip is in its test split.
class RateFake : public Method {
 public:
  RateFake(std::string name, double fps, double lift = 0, bool odd_only = false, bool any_rate = true)
      : name_(std::move(name)), lift_(lift), odd_only_(odd_only), any_rate_(any_rate), dir_("/runs/" + name_) {
    options_.fps = fps;
  }
  std::string name() const override { return name_; }
  int64_t channels() const override { return 8; }
  int64_t code_numbers() const override { return 4 * channels(); }
  const std::filesystem::path& run_dir() const override { return dir_; }
  std::vector<data::Split> split_of(const std::vector<data::Clip>& clips) const override {
    return std::vector<data::Split>(clips.size(), data::Split::Test);
  }
  const data::DatasetOptions& dataset_options() const override { return options_; }
  bool decodes_any_rate() const override { return any_rate_; }
  data::Clip reconstruct(const data::Clip& clip) override {
    rates.push_back(clip.fps);
    data::Clip out = clip;
    out.root_positions = clip.root_positions.clone();
    auto height = out.root_positions.select(1, 1);
    if (odd_only_) {
      height.slice(0, 1, clip.num_frames(), 2).add_(static_cast<float>(lift_));
    } else {
      height.add_(static_cast<float>(lift_));
    }
    return out;
  }
  nlohmann::json describe() const override { return {{"dir", dir_.string()}, {"label", label()}}; }
  std::vector<double> rates;  // the frame rate of every clip it was given

 private:
  std::string name_;
  double lift_;
  bool odd_only_, any_rate_;
  std::filesystem::path dir_;
  data::DatasetOptions options_;
};

std::vector<data::Clip> walks(double fps) {
  std::vector<data::Clip> clips;
  const auto& styles = data::default_gait_styles();
  for (size_t i = 0; i < 3; ++i) {
    clips.push_back(data::synthesize_gait(styles[i % 2], 2.0, fps, i));
    clips.back().name = "clip" + std::to_string(i);
  }
  return clips;
}

EvalOptions table1_only() {
  EvalOptions options;
  options.inbetween = false;
  return options;
}

TEST(EvalRates, RunsShareOneRate) {
  RateFake a("A", 30), b("B", 60), native("Native", 0), also_30("Also", 30);
  EXPECT_DOUBLE_EQ(runs_fps({&a, &also_30}), 30.0);
  EXPECT_DOUBLE_EQ(runs_fps({&native}), 0.0);  // every clip at its own rate
  EXPECT_DOUBLE_EQ(runs_fps({&native, &a}), 30.0);
  try {
    runs_fps({&a, &b});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string what = e.what();
    for (const char* part : {"/runs/A", "30 fps", "/runs/B", "60 fps"}) {
      EXPECT_NE(what.find(part), std::string::npos) << part << " in: " << what;
    }
  }
  // A run at each clip's own rate beside one at 30 fps: only on 30 fps clips.
  const auto at_30 = walks(30.0);
  EXPECT_NO_THROW(evaluate({&native, &a}, at_30, {0, 1}, table1_only()));
  const auto at_60 = walks(60.0);
  try {
    evaluate({&native, &a}, at_60, {0}, table1_only());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/runs/Native"), std::string::npos) << what;
    EXPECT_NE(what.find("clip0"), std::string::npos) << what;
  }
}

TEST(EvalRates, Table1IsScoredAtTheRunsRate) {
  const auto clips = walks(60.0);
  RateFake perfect("Perfect", 30);
  auto r = evaluate({&perfect}, clips, {0, 1, 2}, table1_only());
  EXPECT_DOUBLE_EQ(r.fps, 30.0);
  int64_t frames = 0;
  for (const auto& c : clips) frames += data::resample(c, 30.0).num_frames();
  EXPECT_EQ(r.frames, frames);
  EXPECT_NEAR(r.seconds_of_motion, frames / 30.0, 1e-9);
  // Table 1 gave it the clips at 30 fps, the super-resolution table at their own 60.
  ASSERT_EQ(perfect.rates.size(), 6u);
  for (size_t i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(perfect.rates[i], 30.0);
  for (size_t i = 3; i < 6; ++i) EXPECT_DOUBLE_EQ(perfect.rates[i], 60.0);
  EXPECT_NEAR(r.reconstruction[0].values.at("position_cm"), 0.0, 1e-12);
  EXPECT_NE(results_markdown(r, "").find("resampled to the runs' 30 fps"), std::string::npos);
  EXPECT_EQ(results_json(r)["reconstruction_fps"], 30.0);

  // Runs at each clip's own rate: the clips as loaded.
  RateFake native("Native", 0);
  auto n = evaluate({&native}, clips, {0}, table1_only());
  EXPECT_DOUBLE_EQ(n.fps, 0.0);
  EXPECT_EQ(n.frames, clips[0].num_frames());
  EXPECT_TRUE(results_json(n)["reconstruction_fps"].is_null());
}

TEST(SuperResolution, KnownSeenAndUnseenErrors) {
  const auto clips = walks(60.0);
  RateFake perfect("Perfect", 30), odd("Odd", 30, 2.0, /*odd_only=*/true),
      lifted("Lifted", 30, 2.0, /*odd_only=*/false, /*any_rate=*/false);
  auto r = evaluate({&perfect, &odd, &lifted}, clips, {0, 1, 2}, table1_only());
  const auto& s = r.superres;
  EXPECT_EQ(s.note, "");
  EXPECT_DOUBLE_EQ(s.fps, 30.0);
  EXPECT_EQ(s.clip_fps, (std::vector<double>{60.0}));
  EXPECT_EQ(s.multiples, (std::vector<int64_t>{2}));
  EXPECT_EQ(s.clips.size(), 3u);
  int64_t frames = 0, seen = 0;
  for (const auto& c : clips) {
    frames += c.num_frames();
    seen += (c.num_frames() + 1) / 2;  // frames 0, 2, 4, ...
  }
  EXPECT_EQ(s.frames, frames);
  EXPECT_EQ(s.seen_frames, seen);
  EXPECT_EQ(s.unseen_frames, frames - seen);
  EXPECT_GT(s.ground_truth_acl, 0.0);
  ASSERT_EQ(s.rows.size(), 3u);

  // The truth itself: no error anywhere, the truth's ACL; the ratio of two
  // zeros is undefined.
  const auto& p = s.rows[0];
  EXPECT_EQ(p.label, "Perfect-8C");
  EXPECT_FALSE(p.resampled);
  EXPECT_NEAR(p.seen_position_cm, 0.0, 1e-12);
  EXPECT_NEAR(p.unseen_position_cm, 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(p.unseen_over_seen));
  EXPECT_NEAR(p.acl, s.ground_truth_acl, 1e-9);
  EXPECT_NEAR(p.acl_over_truth, 1.0, 1e-12);
  // Exact on the runs' grid, 2 cm off between it: seen 0, unseen 2, and the
  // ratio to a zero seen error is undefined (NaN, null, n/a), not infinite.
  const auto& o = s.rows[1];
  EXPECT_NEAR(o.seen_position_cm, 0.0, 1e-12);
  EXPECT_NEAR(o.unseen_position_cm, 2.0, 1e-4);
  EXPECT_TRUE(std::isnan(o.unseen_over_seen));
  EXPECT_GT(o.acl, s.ground_truth_acl);  // a 2 cm zigzag between frames
  // 2 cm off everywhere: seen = unseen = 2, ratio 1, the truth's ACL.
  const auto& l = s.rows[2];
  EXPECT_TRUE(l.resampled);
  EXPECT_NEAR(l.seen_position_cm, 2.0, 1e-4);
  EXPECT_NEAR(l.unseen_position_cm, 2.0, 1e-4);
  EXPECT_NEAR(l.unseen_over_seen, 1.0, 1e-4);
  EXPECT_NEAR(l.acl, s.ground_truth_acl, 1e-3 * s.ground_truth_acl);

  const auto md = results_markdown(r, "");
  EXPECT_NE(md.find("## Super-resolution"), std::string::npos) << md;
  EXPECT_NE(md.find("| Method | Frames | Seen (cm) ↓ | Unseen (cm) ↓ | Unseen ÷ seen | ACL (m/s^2) | ACL ÷ truth |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| Perfect-8C | decoded at 60 fps | 0.00 | 0.00 | n/a |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Odd-8C | decoded at 60 fps | 0.00 | 2.00 | n/a |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Lifted-8C | resampled from 30 fps | 2.00 | 2.00 | 1.000 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Ground truth | 60 fps | — | — | — |"), std::string::npos) << md;
  const auto j = results_json(r)["superres"];
  EXPECT_EQ(j["fps"], 30.0);
  EXPECT_EQ(j["multiples"], nlohmann::json::array({2}));
  EXPECT_EQ(j["rows"].size(), 3u);
  EXPECT_TRUE(j["rows"][1]["unseen_over_seen"].is_null());
  EXPECT_NEAR(j["rows"][1]["unseen_position_cm"].get<double>(), 2.0, 1e-4);
  EXPECT_EQ(j["rows"][2]["resampled"], true);
  EXPECT_EQ(j["rows"][0]["run"], "/runs/Perfect");
  EXPECT_NEAR(j["ground_truth"]["acl"].get<double>(), s.ground_truth_acl, 1e-12);
}

TEST(SuperResolution, ThirdFramesAtThreeTimesTheRate) {
  const auto clips = walks(90.0);
  RateFake odd("Odd", 30, 2.0, /*odd_only=*/true);
  auto r = evaluate({&odd}, clips, {0}, table1_only());
  const auto& s = r.superres;
  ASSERT_EQ(s.rows.size(), 1u);
  EXPECT_EQ(s.multiples, (std::vector<int64_t>{3}));
  const int64_t T = clips[0].num_frames();
  EXPECT_EQ(s.seen_frames, (T + 2) / 3);  // frames 0, 3, 6, ...
  // Seen frames 0, 3, 6, ... alternate even / odd: half of them are lifted.
  int64_t lifted_seen = 0, lifted_unseen = 0;
  for (int64_t t = 1; t < T; t += 2) (t % 3 == 0 ? lifted_seen : lifted_unseen) += 1;
  EXPECT_NEAR(s.rows[0].seen_position_cm, 2.0 * lifted_seen / s.seen_frames, 1e-4);
  EXPECT_NEAR(s.rows[0].unseen_position_cm, 2.0 * lifted_unseen / s.unseen_frames, 1e-4);
}

TEST(SuperResolution, SkippedWithOneLineSayingWhy) {
  // Clips at the runs' rate, or at a rate that is no integer multiple of it.
  for (double fps : {30.0, 45.0}) {
    RateFake a("A", 30);
    auto r = evaluate({&a}, walks(fps), {0}, table1_only());
    EXPECT_TRUE(r.superres.rows.empty());
    EXPECT_NE(r.superres.note.find("no evaluated clip's frame rate is an integer multiple (2 or more) of the runs' 30 fps"),
              std::string::npos)
        << r.superres.note;
    EXPECT_EQ(a.rates.size(), 1u);  // Table 1 only
    const auto md = results_markdown(r, "");
    EXPECT_EQ(md.find("## Super-resolution"), std::string::npos) << md;
    EXPECT_NE(md.find("\n" + r.superres.note + ".\n"), std::string::npos) << md;
    EXPECT_EQ(results_json(r)["superres"]["note"], r.superres.note);
  }
  // Runs at each clip's own rate have no grid to be above.
  RateFake native("Native", 0);
  auto n = evaluate({&native}, walks(60.0), {0}, table1_only());
  EXPECT_TRUE(n.superres.rows.empty());
  EXPECT_NE(n.superres.note.find("each clip's own frame rate"), std::string::npos) << n.superres.note;
  // Turned off.
  RateFake a("A", 30);
  auto options = table1_only();
  options.superres = false;
  auto off = evaluate({&a}, walks(60.0), {0, 1}, options);
  EXPECT_TRUE(off.superres.rows.empty());
  EXPECT_NE(off.superres.note.find("--no-superres"), std::string::npos);
  EXPECT_EQ(a.rates.size(), 2u);  // Table 1 only
}

TEST(Evaluation, SplitAllSelectsEveryClip) {
  const auto clips = walks(30.0);
  EXPECT_EQ(every_clip(clips, 0), (std::vector<int64_t>{0, 1, 2}));
  EXPECT_EQ(every_clip(clips, 5), (std::vector<int64_t>{0, 1, 2}));
  EXPECT_EQ(every_clip(clips, 2), (std::vector<int64_t>{0, 1}));  // spread as common_clips spreads
  EXPECT_THROW(every_clip({}, 0), Error);
  // Whatever split the runs would give them: here every clip is "test" for
  // the fake, and every_clip does not even ask.
  RateFake a("A", 30);
  auto r = evaluate({&a}, clips, every_clip(clips, 0), table1_only());
  EXPECT_EQ(r.clips, (std::vector<std::string>{"clip0", "clip1", "clip2"}));
}

}  // namespace
}  // namespace funphase::eval
