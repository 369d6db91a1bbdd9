// funphase reconstruct: encode a motion and decode it again, at any frame
// rate (super-resolution) or for a subset of joints.
#include <cmath>

#include "app_common.h"
#include "command.h"
#include "funphase/runtime/runtime.h"
#include "funphase/core/error.h"
#include "funphase/data/resample.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/deepphase_run.h"
#include "funphase/train/run_folder.h"

namespace funphase::cli::cmd_reconstruct {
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
  sub.add_option("--fps", a->fps, "output frame rate (0: the input's; DeepPhase runs resample from their own rate)")
      ->capture_default_str();
  sub.add_option("--joints", a->joints,
                 "decode only these joints (names or indices, comma-separated); the others keep the input's motion");
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  return [a] {
    if (train::RunFolder(a->run).kind() == train::RunKind::DeepPhase) {
      // The PAE reconstructs whole windows at its own frame rate; other rates
      // are interpolated from that (SLERP), not decoded.
      if (!a->joints.empty()) throw Error("--joints: a DeepPhase run reconstructs every joint (" + a->run + ")");
      auto trained = train::load_trained_deepphase(a->run, parse_device(a->device));
      auto clip = read_clip(a->input);
      auto out = train::deepphase_reconstruct_clip(trained, clip);
      const double fps = a->fps > 0 ? a->fps : clip.fps;
      write_clip(a->out, std::abs(fps - out.fps) > 1e-9 ? data::resample(out, fps) : out);
      return 0;
    }
    auto trained = train::load_trained_model(a->run, parse_device(a->device));
    auto clip = read_clip(a->input);
    std::vector<int64_t> joints;
    if (!a->joints.empty()) joints = parse_joint_list(a->joints, clip.skeleton);
    note_unseen_skeleton(trained, clip, "reconstruct");
    auto code = train::encode_clip(trained, clip);
    const double fps = a->fps > 0 ? a->fps : clip.fps;
    write_clip(a->out, train::decode_clip(trained, code, clip.skeleton, fps, joints, &clip));
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("reconstruct", "Encode and decode a BVH file at any frame rate or joint subset", 41, setup);

}  // namespace funphase::cli::cmd_reconstruct
