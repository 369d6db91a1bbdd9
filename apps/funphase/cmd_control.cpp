// funphase control: drive a trained controller along a path, frame by frame,
// and write the motion as BVH (docs/controller.md).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include "app_common.h"
#include "command.h"
#include "funphase/control/generate.h"
#include "funphase/core/error.h"
#include "funphase/data/resample.h"

namespace funphase::cli::cmd_control {
namespace {

struct ControlArgs {
  std::string run, path, style, out;
  double speed = 100, seconds = 10, fps = 0;
  double bias_position = control::GenerateOptions{}.bias_position;
  double bias_direction = control::GenerateOptions{}.bias_direction;
};

int run(const ControlArgs& a) {
  // Bad input fails before any loading.
  control::GenerateOptions options;
  options.seconds = a.seconds;
  options.style = a.style;
  options.bias_position = a.bias_position;
  options.bias_direction = a.bias_direction;
  options.validate();
  auto path = control::make_path(a.path, a.speed, a.seconds);
  if (a.fps < 0 || !std::isfinite(a.fps)) throw Error("--fps must be > 0");
  auto controller = control::load_trained_controller(a.run);
  const auto t0 = std::chrono::steady_clock::now();
  auto generated = control::generate_along_path(controller, path, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& e = generated.error;
  const int64_t frames = generated.clip.num_frames();
  std::printf("generated %lld frames at %g fps along %s (%.0f cm) in %.2f s (%.3f ms a frame, %s phases)\n",
              static_cast<long long>(frames), generated.clip.fps, a.path.c_str(), path.length(), seconds,
              1000.0 * seconds / static_cast<double>(frames), control::phase_source_name(controller.info.phase));
  std::printf("trajectory error: mean root distance to the path %.2f cm (max %.2f), to the timed target %.2f cm, "
              "heading error %.2f deg; travelled %.0f cm (%.0f cm/s); foot sliding %.4f\n",
              e.mean_distance_cm, e.max_distance_cm, e.mean_target_distance_cm, e.mean_heading_deg, e.travelled_cm,
              e.travelled_cm / std::max(1e-9, a.seconds), e.foot_sliding);
  auto clip = a.fps > 0 && std::abs(a.fps - generated.clip.fps) > 1e-9 ? data::resample(generated.clip, a.fps)
                                                                        : generated.clip;
  write_clip(a.out, clip);
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<ControlArgs>();
  sub.add_option("run", a->run, "controller run folder (train-controller --out)")->required();
  sub.add_option("--path", a->path, "circle, line, zigzag or a waypoint FILE.json (docs/controller.md)")->required();
  sub.add_option("--speed", a->speed, "speed along the path, cm/s (a file's waypoints may set their own)")
      ->capture_default_str();
  sub.add_option("--seconds", a->seconds, "length of the motion")->capture_default_str();
  sub.add_option("--style", a->style, "style label (default: the controller's first)");
  sub.add_option("--bias-position", a->bias_position,
                 "how far the near future trajectory is pulled from the controller's own guess to the path "
                 "(> 0; PFNN's responsive mode: 2)")
      ->capture_default_str();
  sub.add_option("--bias-direction", a->bias_direction,
                 "the same for the facing direction (> 0; PFNN's responsive mode: 5)")
      ->capture_default_str();
  sub.add_option("--fps", a->fps, "frame rate of the written BVH (default: the controller's)");
  sub.add_option("--out", a->out, "BVH file to write")->required();
  return [a] { return run(*a); };
}

}  // namespace

FUNPHASE_COMMAND("control", "Drive a trained controller along a path and write BVH", 61, setup);

}  // namespace funphase::cli::cmd_control
