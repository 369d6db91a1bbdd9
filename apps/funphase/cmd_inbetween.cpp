// funphase inbetween: encode only every K-th frame (the keyframes) and decode
// every frame (paper Table 7).
#include "app_common.h"
#include "command.h"
#include "funphase/runtime/runtime.h"
#include "funphase/data/resample.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/inbetween_eval.h"

namespace funphase::cli::cmd_inbetween {
namespace {

struct InbetweenArgs {
  std::string run, input, out, device = "cpu";
  int64_t every = 5;
  double fps = 0;
  bool free = false;
};

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<InbetweenArgs>();
  sub.add_option("run", a->run, "run folder of a trained model")->required();
  sub.add_option("input", a->input, "BVH file whose keyframes are kept")->required();
  sub.add_option("--keyframe-every", a->every, "keyframe distance K in frames (at the model's rate)")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{1}, int64_t{100000}));
  sub.add_option("--out", a->out, "BVH file to write")->required();
  sub.add_option("--fps", a->fps, "output frame rate (0: the input's)")->capture_default_str();
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  sub.add_flag("--free", a->free,
               "leave the model's output as it is; by default it is made to pass through the keyframes "
               "(their errors interpolated between them and taken off)");
  return [a] {
    auto trained = train::load_trained_model(a->run, parse_device(a->device));
    auto clip = read_clip(a->input);
    note_unseen_skeleton(trained, clip, "inbetween");
    auto code = train::encode_clip(trained, clip, a->every);
    const double out_fps = a->fps > 0 ? a->fps : clip.fps;
    if (a->free) {
      write_clip(a->out, train::decode_clip(trained, code, clip.skeleton, out_fps));
      return 0;
    }
    // The keyframes are frames at the model's rate: enforce them there.
    const double rate = train::model_fps(trained, clip);
    const data::Clip source = clip.fps == rate ? clip : data::resample(clip, rate);
    auto out = train::enforce_clip_keyframes(train::decode_clip(trained, code, clip.skeleton, rate), source, a->every);
    write_clip(a->out, out_fps == rate ? out : data::resample(out, out_fps));
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("inbetween", "Rebuild every frame from keyframes only (in-betweening)", 43, setup);

}  // namespace funphase::cli::cmd_inbetween
