// funphase reconstruct: encode a motion and decode it again, at any frame
// rate (super-resolution) or for a subset of joints.
#include "app_common.h"
#include "command.h"
#include "funphase/core/runtime.h"
#include "funphase/train/clip_codec.h"

namespace funphase::cli {
namespace {

struct ReconstructArgs {
  std::string run, input, out, joints, device = "cpu";
  double fps = 0;
};

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<ReconstructArgs>();
  sub.add_option("run", a->run, "run folder of a trained model")->required();
  sub.add_option("input", a->input, "BVH file")->required();
  sub.add_option("--out", a->out, "BVH file to write")->required();
  sub.add_option("--fps", a->fps, "output frame rate (0: the input's)")->capture_default_str();
  sub.add_option("--joints", a->joints,
                 "decode only these joints (names or indices, comma-separated); the others keep the input's motion");
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  return [a] {
    auto trained = train::load_trained_model(a->run, parse_device(a->device));
    auto clip = read_clip(a->input);
    std::vector<int64_t> joints;
    if (!a->joints.empty()) joints = parse_joint_list(a->joints, clip.skeleton);
    auto code = train::encode_clip(trained, clip);
    const double fps = a->fps > 0 ? a->fps : clip.fps;
    write_clip(a->out, train::decode_clip(trained, code, clip.skeleton, fps, joints, &clip));
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("reconstruct", "Encode and decode a BVH file at any frame rate or joint subset", 41, setup);

}  // namespace funphase::cli
