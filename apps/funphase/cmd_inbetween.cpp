// funphase inbetween: encode only every K-th frame (the keyframes) and decode
// every frame (paper Table 7).
#include "app_common.h"
#include "command.h"
#include "funphase/core/runtime.h"
#include "funphase/train/clip_codec.h"

namespace funphase::cli {
namespace {

struct InbetweenArgs {
  std::string run, input, out, device = "cpu";
  int64_t every = 5;
  double fps = 0;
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
  return [a] {
    auto trained = train::load_trained_model(a->run, parse_device(a->device));
    auto clip = read_clip(a->input);
    auto code = train::encode_clip(trained, clip, a->every);
    write_clip(a->out, train::decode_clip(trained, code, clip.skeleton, a->fps > 0 ? a->fps : clip.fps));
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("inbetween", "Rebuild every frame from keyframes only (in-betweening)", 43, setup);

}  // namespace funphase::cli
