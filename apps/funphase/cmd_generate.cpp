// funphase generate: sample styled motion from a diffusion run with DDIM,
// optionally from sparse keyframes or completing a partial body.
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "app_common.h"
#include "command.h"
#include "funphase/core/error.h"
#include "funphase/runtime/runtime.h"
#include "funphase/diffusion/generate.h"

namespace funphase::cli::cmd_generate {
namespace {

struct GenerateArgs {
  std::string run, style, skeleton, out, keyframes, complete, joints, device = "cpu";
  int64_t count = 1, every = 10;
  double seconds = 0, fps = 0;
  diffusion::SamplingOptions sampling;
};

int run(const GenerateArgs& a) {
  namespace fs = std::filesystem;
  if (!a.keyframes.empty() && !a.complete.empty()) throw Error("give either --keyframes or --complete, not both");
  if (!a.complete.empty() && a.joints.empty()) throw Error("--complete needs --joints (the joints to generate)");
  if (a.complete.empty() && !a.joints.empty()) throw Error("--joints is only used with --complete");
  auto run = diffusion::load_diffusion_run(a.run, parse_device(a.device));
  if (!a.style.empty()) diffusion::style_index(run, a.style);  // unknown style: fail before any work
  diffusion::GenerateRequest request;
  request.style = a.style;
  request.skeleton = a.skeleton;
  request.count = a.count;
  request.seconds = a.seconds;
  request.fps = a.fps;
  request.sampling = a.sampling;
  data::Clip input;
  if (!a.keyframes.empty()) {
    input = read_clip(a.keyframes);
    request.keyframes = &input;
    request.keyframe_every = a.every;
  } else if (!a.complete.empty()) {
    input = read_clip(a.complete);
    request.complete = &input;
    request.joints = parse_joint_list(a.joints, input.skeleton);
  }
  const auto start = std::chrono::steady_clock::now();
  auto motions = diffusion::generate(run, request);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "funphase generate: %s, %lld motion(s), %lld DDIM steps, eta %g, guidance %g: %.2f s\n",
               run.variant().c_str(), static_cast<long long>(a.count), static_cast<long long>(a.sampling.steps),
               a.sampling.eta, a.sampling.guidance, seconds);
  fs::create_directories(a.out);
  for (const auto& m : motions) write_clip(fs::path(a.out) / (m.clip.name + ".bvh"), m.clip);
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<GenerateArgs>();
  sub.add_option("run", a->run, "diffusion run folder (from train-diffusion)")->required();
  sub.add_option("--style", a->style, "style (class) to generate; empty: unconditional");
  sub.add_option("--skeleton", a->skeleton,
                 "skeleton to generate on, by name (the autoencoder's skeletons.json); in a run trained with "
                 "--condition skeleton also the class. Default: the first");
  sub.add_option("--count", a->count, "motions to generate")->capture_default_str()->check(CLI::Range(int64_t{1}, int64_t{100000}));
  sub.add_option("--seconds", a->seconds, "length of each motion (0: one window)")->capture_default_str();
  sub.add_option("--fps", a->fps, "output frame rate (0: the model's)")->capture_default_str();
  sub.add_option("--out", a->out, "folder for the BVH files")->required();
  sub.add_option("--steps", a->sampling.steps, "DDIM steps (1..T; the paper uses 900)")->capture_default_str();
  sub.add_option("--eta", a->sampling.eta, "DDIM stochasticity (0 deterministic, 1 DDPM-like)")->capture_default_str();
  sub.add_option("--guidance", a->sampling.guidance, "classifier-free guidance scale on the style (1: off)")
      ->capture_default_str();
  sub.add_option("--seed", a->sampling.seed, "noise seed")->capture_default_str();
  sub.add_option("--keyframes", a->keyframes, "BVH whose keyframes condition the motion");
  sub.add_option("--every", a->every, "keyframe distance in frames (model rate)")->capture_default_str()
      ->check(CLI::Range(int64_t{1}, int64_t{100000}));
  sub.add_option("--complete", a->complete, "BVH to complete: the --joints are generated, the rest kept");
  sub.add_option("--joints", a->joints, "joints to generate with --complete (names or indices, comma-separated)");
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  return [a] { return run(*a); };
}

}  // namespace

FUNPHASE_COMMAND("generate", "Generate styled motion with the phase diffusion model (DDIM)", 51, setup);

}  // namespace funphase::cli::cmd_generate
