// funphase decode: motion from a phases JSON written by `funphase encode`
// (or edited / generated elsewhere).
#include <nlohmann/json.hpp>

#include "app_common.h"
#include "command.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/runtime/runtime.h"
#include "funphase/train/clip_codec.h"

namespace funphase::cli::cmd_decode {
namespace {

struct DecodeArgs {
  std::string run, phases, out, device = "cpu", skeleton;
  double fps = 0;
};

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<DecodeArgs>();
  sub.add_option("run", a->run, "run folder of a trained FunPhase model")->required();
  sub.add_option("phases", a->phases, "phases JSON")->required();
  sub.add_option("--out", a->out, "BVH file to write")->required();
  sub.add_option("--fps", a->fps, "output frame rate (0: the phases file's)")->capture_default_str();
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  sub.add_option("--skeleton", a->skeleton,
                 "decode on the run's skeleton of this name (a --data source of a multi-skeleton run) instead of "
                 "the one the phases were encoded on: the same latent motion on another body");
  return [a] {
    auto trained = train::load_trained_model(a->run, parse_device(a->device));
    nlohmann::json json;
    try {
      json = nlohmann::json::parse(read_file(a->phases));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(a->phases, 0, std::string("malformed JSON: ") + e.what());
    }
    auto code = train::clip_code_from_json(json, a->phases);
    if (!a->skeleton.empty()) code.skeleton = train::skeleton_named(trained, a->skeleton);
    if (code.skeleton < 0 || code.skeleton >= static_cast<int64_t>(trained.skeletons.size())) {
      throw InputError(a->phases, 0, "skeleton " + std::to_string(code.skeleton) +
                                         " is not one of the run's (phases encoded zero-shot on a skeleton it never "
                                         "trained on cannot name it here: use reconstruct, or --skeleton NAME)");
    }
    if (code.windows.front().shift.size(0) != trained.config.model.channels) {
      throw InputError(a->phases, 0, "has " + std::to_string(code.windows.front().shift.size(0)) +
                                         " channels; the run's model has " + std::to_string(trained.config.model.channels));
    }
    const auto& skeleton = trained.skeletons[static_cast<size_t>(code.skeleton)].skeleton;
    auto clip = train::decode_clip(trained, code, skeleton, a->fps > 0 ? a->fps : code.fps);
    clip.name = std::filesystem::path(a->out).stem().string();
    write_clip(a->out, clip);
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("decode", "Decode a phases JSON into a BVH file at any frame rate", 42, setup);

}  // namespace funphase::cli::cmd_decode
