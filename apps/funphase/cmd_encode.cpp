// funphase encode: the periodic parameters of every window and the per-frame
// phase manifold of a motion.
#include <cstdio>

#include <nlohmann/json.hpp>

#include "app_common.h"
#include "command.h"
#include "funphase/core/atomic_file.h"
#include "funphase/runtime/runtime.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/deepphase_run.h"
#include "funphase/train/run_folder.h"

namespace funphase::cli::cmd_encode {
namespace {

struct EncodeArgs {
  std::string run, input, out, device = "cpu";
  bool no_manifold = false;
};

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<EncodeArgs>();
  sub.add_option("run", a->run, "run folder of a trained FunPhase (or DeepPhase) model")->required();
  sub.add_option("input", a->input, "BVH file")->required();
  sub.add_option("--out", a->out, "phases JSON to write")->required();
  sub.add_flag("--no-manifold", a->no_manifold, "skip the per-frame phase manifold (one window per frame)");
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  return [a] {
    if (train::RunFolder(a->run).kind() == train::RunKind::DeepPhase) {
      // DeepPhase: per-frame (s, a, f, b) and manifold through a window centred on each frame.
      auto trained = train::load_trained_deepphase(a->run, parse_device(a->device));
      auto clip = read_clip(a->input);
      auto frames = train::deepphase_encode_frames(trained, clip);
      auto json = train::deepphase_frames_to_json(trained, frames);
      json["source"] = a->input;
      write_text_atomically(a->out, json.dump() + "\n");
      std::printf("wrote %s (%s: %lld frames at %g fps, %lld channels, per-frame manifold)\n", a->out.c_str(),
                  trained.label().c_str(), static_cast<long long>(frames.shift.size(0)), trained.fps(),
                  static_cast<long long>(trained.config.model.channels));
      return 0;
    }
    auto trained = train::load_trained_model(a->run, parse_device(a->device));
    auto clip = read_clip(a->input);
    note_unseen_skeleton(trained, clip, "encode");
    auto code = train::encode_clip(trained, clip);
    torch::Tensor manifold;
    if (!a->no_manifold) manifold = train::phase_manifold(trained, clip);
    auto json = train::clip_code_to_json(code, manifold);
    json["source"] = a->input;
    write_text_atomically(a->out, json.dump() + "\n");
    std::printf("wrote %s (%zu windows of %lld frames, %lld channels%s)\n", a->out.c_str(), code.windows.size(),
                static_cast<long long>(code.window_frames), static_cast<long long>(trained.config.model.channels),
                manifold.defined() ? ", per-frame manifold" : "");
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("encode", "Encode a BVH file into periodic phase parameters (JSON)", 40, setup);

}  // namespace funphase::cli::cmd_encode
