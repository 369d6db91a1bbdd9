// The reconstruction and physical metrics; docs/metrics.md has the formulas.
#include "funphase/eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace funphase::eval {
namespace {

constexpr double kUndefined = std::numeric_limits<double>::quiet_NaN();  // a metric with no data

double sum_of(const torch::Tensor& t) { return t.sum().item<double>(); }

void check_motion(const Motion& m, const char* what) {
  if (!m.positions.defined() || m.positions.dim() != 3 || m.positions.size(2) != 3 || m.positions.size(0) < 1) {
    throw Error(std::string(what) + ": motion positions must be [T, J, 3] with T >= 1");
  }
  if (!(m.fps > 0)) throw Error(std::string(what) + ": motion fps must be > 0");
}

void check_pair(const Motion& m, const Motion* ref, const MetricInfo& info) {
  check_motion(m, info.name.c_str());
  if (!info.needs_reference) return;
  if (!ref) throw Error(info.name + ": needs a reference motion");
  check_motion(*ref, info.name.c_str());
  if (ref->positions.sizes() != m.positions.sizes()) {
    throw Error(info.name + ": motion has " + std::to_string(m.num_frames()) + " frames of " +
                std::to_string(m.positions.size(1)) + " joints, the reference " + std::to_string(ref->num_frames()) +
                " of " + std::to_string(ref->positions.size(1)));
  }
}

torch::Tensor feet_of(const Motion& m, const char* what) {
  if (m.feet.empty()) throw Error(std::string(what) + ": the motion has no foot joints");
  const int64_t J = m.positions.size(1);
  for (int64_t f : m.feet) {
    if (f < 0 || f >= J) throw Error(std::string(what) + ": foot joint " + std::to_string(f) + " outside the skeleton");
  }
  return m.positions.index_select(1, torch::tensor(m.feet, torch::kInt64));  // [T, F, 3]
}

// ‖(Δx, Δz)‖ between consecutive frames of [T, ..., 3] -> [T-1, ...].
torch::Tensor horizontal_steps(const torch::Tensor& p) {
  auto d = p.narrow(0, 1, p.size(0) - 1) - p.narrow(0, 0, p.size(0) - 1);
  auto dx = d.select(-1, 0), dz = d.select(-1, 2);
  return torch::sqrt(dx * dx + dz * dz);
}

class SumAccumulator : public MetricAccumulator {
 public:
  explicit SumAccumulator(const SummedMetric& metric) : metric_(metric) {}
  void add(const Motion& motion, const Motion* reference) override {
    check_pair(motion, reference, metric_.info());
    auto p = metric_.parts(motion, reference);
    if (sums_.empty()) sums_.assign(p.size(), 0.0);
    for (size_t i = 0; i < p.size(); ++i) sums_[i] += p[i];
  }
  double value() const override { return sums_.empty() ? kUndefined : metric_.combine(sums_); }

 private:
  const SummedMetric& metric_;
  std::vector<double> sums_;
};

double ratio(double a, double b) { return b > 0 ? a / b : kUndefined; }

// --- The metrics. ---

class PositionError : public SummedMetric {
 public:
  PositionError() : SummedMetric({"position_cm", "Position (cm)", "cm", Direction::LowerIsBetter, true}) {}
  std::vector<double> parts(const Motion& m, const Motion* ref) const override {
    auto d = (m.positions - ref->positions).norm(2, -1);
    return {sum_of(d), static_cast<double>(d.numel())};
  }
  double combine(const std::vector<double>& s) const override { return ratio(s[0], s[1]); }
};

class RotationError : public SummedMetric {
 public:
  RotationError() : SummedMetric({"rotation_rad", "Orientation (rad)", "rad", Direction::LowerIsBetter, true}) {}
  std::vector<double> parts(const Motion& m, const Motion* ref) const override {
    if (!m.local_rotations.defined() || !ref->local_rotations.defined()) {
      throw Error("rotation_rad: motion without local rotations");
    }
    auto angle = motion::geodesic_angle(m.local_rotations, ref->local_rotations);
    return {sum_of(angle), static_cast<double>(angle.numel())};
  }
  double combine(const std::vector<double>& s) const override { return ratio(s[0], s[1]); }
};

// NPSS features: the 6D local rotations of every joint but the root ([T, 6(J-1)]),
// i.e. joint angles as Gopalakrishnan et al. use them, in a continuous form
// without quaternion sign flips. The root's global rotation and trajectory
// are left out: a trajectory is not periodic over a segment and would turn
// into the spectrum of a ramp.
torch::Tensor npss_features(const Motion& m) {
  const int64_t J = m.local_rotations.size(1);
  if (J < 2) return m.local_rotations.new_zeros({m.num_frames(), 0});
  auto r = motion::matrix_to_6d(m.local_rotations.narrow(1, 1, J - 1));  // [T, J-1, 6]
  return r.reshape({m.num_frames(), -1});
}

class Npss : public SummedMetric {
 public:
  explicit Npss(double segment_seconds)
      : SummedMetric({"npss", "NPSS", "", Direction::LowerIsBetter, true}), segment_seconds_(segment_seconds) {}
  std::vector<double> parts(const Motion& m, const Motion* ref) const override {
    if (!m.local_rotations.defined() || !ref->local_rotations.defined()) throw Error("npss: motion without rotations");
    auto pred = npss_features(m), real = npss_features(*ref);
    const int64_t T = pred.size(0);
    const int64_t S = std::max<int64_t>(2, static_cast<int64_t>(std::llround(segment_seconds_ * m.fps)));
    double weighted = 0, weight = 0;
    if (T < S) {
      if (T >= 2) std::tie(weighted, weight) = npss_sums(pred, real);
    } else {
      for (int64_t s = 0; s + S <= T; s += S) {
        auto [a, b] = npss_sums(pred.narrow(0, s, S), real.narrow(0, s, S));
        weighted += a;
        weight += b;
      }
    }
    return {weighted, weight};
  }
  double combine(const std::vector<double>& s) const override { return ratio(s[0], s[1]); }

 private:
  double segment_seconds_;
};

class FootSliding : public SummedMetric {
 public:
  explicit FootSliding(double contact_cm)
      : SummedMetric({"foot_sliding", "Sliding", "ratio", Direction::LowerIsBetter, false}), contact_cm_(contact_cm) {}
  std::vector<double> parts(const Motion& m, const Motion*) const override {
    auto feet = feet_of(m, "foot_sliding");
    const int64_t T = m.num_frames();
    if (T < 2) return {0, 0, 0, 0};
    const double ground = feet.select(-1, 1).min().item<double>();
    auto contact = ((feet.select(-1, 1) - ground) < contact_cm_).narrow(0, 0, T - 1).to(torch::kFloat64);  // [T-1,F]
    auto slide = horizontal_steps(feet);                                                       // [T-1,F]
    auto root = horizontal_steps(m.positions.select(1, 0));                                    // [T-1]
    return {sum_of(contact * slide), sum_of(contact), sum_of(root), static_cast<double>(T - 1)};
  }
  double combine(const std::vector<double>& s) const override {
    // No contact at all: nothing slid.
    const double per_contact = s[1] > 0 ? s[0] / s[1] : 0.0;
    if (per_contact == 0.0) return 0.0;  // nothing slid: 0 even when the root stood still
    return ratio(per_contact, ratio(s[2], s[3]));
  }

 private:
  double contact_cm_;
};

class FootSkate : public SummedMetric {
 public:
  FootSkate(double height_cm, double speed_cm_s)
      : SummedMetric({"foot_skate", "Skate ratio", "ratio", Direction::LowerIsBetter, false}),
        height_cm_(height_cm), speed_cm_s_(speed_cm_s) {}
  std::vector<double> parts(const Motion& m, const Motion*) const override {
    auto feet = feet_of(m, "foot_skate");
    const int64_t T = m.num_frames();
    if (T < 2) return {0, 0};
    const double ground = feet.select(-1, 1).min().item<double>();
    auto low = (feet.select(-1, 1) - ground) < height_cm_;  // [T,F]
    auto contact = low.narrow(0, 0, T - 1) & low.narrow(0, 1, T - 1);
    auto fast = horizontal_steps(feet) * m.fps > speed_cm_s_;
    auto skate = (contact & fast).to(torch::kFloat64);
    return {sum_of(skate), static_cast<double>(skate.numel())};
  }
  double combine(const std::vector<double>& s) const override { return ratio(s[0], s[1]); }

 private:
  double height_cm_, speed_cm_s_;
};

class Penetration : public SummedMetric {
 public:
  Penetration() : SummedMetric({"penetration_cm", "Penetration (cm)", "cm", Direction::LowerIsBetter, false}) {}
  std::vector<double> parts(const Motion& m, const Motion*) const override {
    auto feet = feet_of(m, "penetration_cm");
    auto depth = (m.ground_cm - feet.select(-1, 1)).clamp_min(0.0);
    return {sum_of(depth), static_cast<double>(depth.numel())};
  }
  double combine(const std::vector<double>& s) const override { return ratio(s[0], s[1]); }
};

class Acl : public SummedMetric {
 public:
  Acl() : SummedMetric({"acl", "ACL (m/s^2)", "m/s^2", Direction::LowerIsBetter, false}) {}
  std::vector<double> parts(const Motion& m, const Motion*) const override {
    auto [sum, count] = acceleration_sums(m.positions, m.fps);
    return {sum, count};
  }
  double combine(const std::vector<double>& s) const override { return ratio(s[0], s[1]); }
};

class Coherence : public SummedMetric {
 public:
  Coherence() : SummedMetric({"coherence", "Coherence", "ratio", Direction::HigherIsBetter, false}) {}
  std::vector<double> parts(const Motion& m, const Motion*) const override {
    const int64_t T = m.num_frames();
    if (T < 2) return {0, 0, 0, 0};
    auto d = (m.positions.narrow(0, 1, T - 1) - m.positions.narrow(0, 0, T - 1)).norm(2, -1);  // [T-1,J]
    auto root = horizontal_steps(m.positions.select(1, 0));
    return {sum_of(d), static_cast<double>(d.numel()), sum_of(root), static_cast<double>(T - 1)};
  }
  double combine(const std::vector<double>& s) const override { return ratio(ratio(s[0], s[1]), ratio(s[2], s[3])); }
};

std::pair<double, double> npss_impl(const torch::Tensor& predicted, const torch::Tensor& reference, bool real_part) {
  if (predicted.dim() != 2 || predicted.sizes() != reference.sizes()) {
    throw Error("npss: sequences must both be [T, F] of the same shape");
  }
  auto spectrum = [&](const torch::Tensor& x) {
    auto X = torch::fft::fft(x.to(torch::kFloat64), c10::nullopt, 0);
    auto re = torch::real(X);
    return real_part ? re * re : re * re + torch::imag(X) * torch::imag(X);  // [T, F]
  };
  auto p_pred = spectrum(predicted), p_real = spectrum(reference);
  auto total_pred = p_pred.sum(0), total_real = p_real.sum(0);  // [F]
  // Features that carry no power in either are nothing to compare.
  auto keep = (total_pred > 0) | (total_real > 0);
  auto safe = [](const torch::Tensor& t) { return torch::where(t > 0, t, torch::ones_like(t)); };
  auto cdf_pred = torch::cumsum(p_pred / safe(total_pred), 0);
  auto cdf_real = torch::cumsum(p_real / safe(total_real), 0);
  auto emd = (cdf_pred - cdf_real).abs().sum(0);  // [F]
  auto w = total_real * keep.to(torch::kFloat64);
  return {sum_of(emd * w), sum_of(w)};
}

}  // namespace

std::unique_ptr<MetricAccumulator> SummedMetric::start() const { return std::make_unique<SumAccumulator>(*this); }

double lowest_foot_height(const torch::Tensor& positions, const std::vector<int64_t>& feet) {
  if (feet.empty()) return 0.0;
  const int64_t J = positions.size(-2);
  for (int64_t f : feet) {
    if (f < 0 || f >= J) throw Error("foot joint " + std::to_string(f) + " outside the skeleton");
  }
  return positions.index_select(-2, torch::tensor(feet, torch::kInt64)).select(-1, 1).min().item<double>();
}

Motion make_motion(const data::Clip& clip, const std::vector<int64_t>& feet, double ground_cm) {
  data::validate_clip(clip);
  torch::NoGradGuard no_grad;
  Motion m;
  m.fps = clip.fps;
  m.local_rotations = motion::quat_to_matrix(clip.rotations.to(torch::kFloat64));
  m.positions = motion::forward_kinematics(m.local_rotations, clip.root_positions.to(torch::kFloat64), clip.skeleton)
                    .positions.contiguous();
  m.feet = feet;
  for (int64_t f : feet) {
    if (f < 0 || f >= clip.num_joints()) {
      throw Error(clip.name + ": foot joint " + std::to_string(f) + " outside the skeleton");
    }
  }
  m.ground_cm = ground_cm;
  return m;
}

Motion make_motion(const data::Clip& clip, const std::vector<int64_t>& feet) {
  Motion m = make_motion(clip, feet, 0.0);
  m.ground_cm = lowest_foot_height(m.positions, feet);
  return m;
}

std::vector<int64_t> select_feet(const motion::Skeleton& skeleton, const std::vector<std::string>& patterns) {
  auto feet = patterns.empty() ? motion::find_foot_joints(skeleton) : motion::find_foot_joints(skeleton, patterns);
  if (feet.empty()) {
    std::string names;
    for (int64_t j = 0; j < std::min<int64_t>(8, skeleton.num_joints()); ++j) {
      names += (j ? ", " : "") + skeleton.names[static_cast<size_t>(j)];
    }
    std::string pats;
    for (const auto& p : patterns.empty() ? motion::default_foot_patterns() : patterns) pats += (pats.empty() ? "" : ",") + p;
    throw Error("no foot joint matches the patterns '" + pats + "' in the skeleton (" + names +
                ", ...); name them with --feet");
  }
  return feet;
}

std::vector<std::string> auto_foot_patterns(const data::Clip& clip) {
  std::vector<std::string> patterns = motion::default_foot_patterns();
  auto feet = motion::find_foot_joints(clip.skeleton);
  auto hands = motion::find_foot_joints(clip.skeleton, {"hand"});
  if (feet.empty() || hands.empty() || clip.num_frames() < 1) return patterns;
  torch::NoGradGuard no_grad;
  auto positions = motion::forward_kinematics(motion::quat_to_matrix(clip.rotations.to(torch::kFloat64)),
                                              clip.root_positions.to(torch::kFloat64), clip.skeleton)
                       .positions;
  const double ground = lowest_foot_height(positions, feet);
  auto median_height = [&](const std::vector<int64_t>& joints) {
    auto h = positions.index_select(1, torch::tensor(joints, torch::kInt64)).select(-1, 1) - ground;
    return h.reshape({-1}).median().item<double>();
  };
  if (median_height(hands) <= 2.0 * median_height(feet) + 5.0) patterns.push_back("hand");
  return patterns;
}

std::pair<double, double> npss_sums(const torch::Tensor& predicted, const torch::Tensor& reference) {
  return npss_impl(predicted, reference, false);
}

std::pair<double, double> npss_sums_real_part(const torch::Tensor& predicted, const torch::Tensor& reference) {
  return npss_impl(predicted, reference, true);
}

std::pair<double, double> acceleration_sums(const torch::Tensor& positions, double fps) {
  const int64_t T = positions.size(0);
  if (T < 3) return {0.0, 0.0};
  auto p = positions.to(torch::kFloat64);
  auto a = p.narrow(0, 2, T - 2) - 2 * p.narrow(0, 1, T - 2) + p.narrow(0, 0, T - 2);  // cm / frame²
  auto mag = a.norm(2, -1) * (fps * fps / 100.0);                                       // m / s²
  return {sum_of(mag), static_cast<double>(mag.numel())};
}

std::vector<std::unique_ptr<Metric>> reconstruction_metrics(const MetricOptions& o) {
  std::vector<std::unique_ptr<Metric>> m;
  m.push_back(std::make_unique<PositionError>());
  m.push_back(std::make_unique<RotationError>());
  m.push_back(std::make_unique<Npss>(o.npss_segment_seconds));
  m.push_back(std::make_unique<FootSliding>(o.sliding_contact_cm));
  m.push_back(std::make_unique<FootSkate>(o.skate_height_cm, o.skate_speed_cm_s));
  m.push_back(std::make_unique<Penetration>());
  m.push_back(std::make_unique<Acl>());
  m.push_back(std::make_unique<Coherence>());
  return m;
}

std::unique_ptr<Metric> make_metric(const std::string& name, const MetricOptions& options) {
  std::string names;
  for (auto& m : reconstruction_metrics(options)) {
    if (m->info().name == name) return std::move(m);
    names += (names.empty() ? "" : ", ") + m->info().name;
  }
  throw Error("unknown metric '" + name + "' (known: " + names + ")");
}

double evaluate(const Metric& metric, const std::vector<Motion>& motions, const std::vector<Motion>& references) {
  if (metric.info().needs_reference && references.size() != motions.size()) {
    throw Error(metric.info().name + ": " + std::to_string(motions.size()) + " motions but " +
                std::to_string(references.size()) + " references");
  }
  auto acc = metric.start();
  for (size_t i = 0; i < motions.size(); ++i) acc->add(motions[i], i < references.size() ? &references[i] : nullptr);
  return acc->value();
}

}  // namespace funphase::eval
