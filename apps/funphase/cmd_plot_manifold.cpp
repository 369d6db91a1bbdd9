// funphase plot-manifold: the paper's Figure 3 for one motion (principal
// components of the per-frame phase manifold next to those of the raw motion
// features) and the per-channel phase parameters over time, as PNG.
#include <cstdio>

#include "app_common.h"
#include "command.h"
#include "funphase/runtime/runtime.h"
#include "funphase/data/resample.h"
#include "funphase/train/clip_codec.h"
#include "funphase/viz/plots.h"

namespace funphase::cli::cmd_plot_manifold {
namespace {

double share(const viz::Pca& p) {
  double s = 0;
  for (int64_t i = 0; i < std::min<int64_t>(2, p.explained.size(0)); ++i) s += p.explained[i].item<double>();
  return 100 * s;
}

struct Args {
  std::string run, out, device = "cpu", size = "1600x1100";
  std::vector<std::string> inputs;
};

// (a sin 2πs, a cos 2πs) per channel and frame: the paper's Eq. 2-3.
torch::Tensor manifold_of(const train::PhaseTrack& track) {
  auto angle = 2 * M_PI * track.shift;
  return torch::stack({track.amplitude * torch::sin(angle), track.amplitude * torch::cos(angle)}, -1).flatten(1);
}

// Figure 3 and the phase parameters of one clip.
torch::Tensor plot_one(train::TrainedModel& trained, const Args& a, const std::string& input, const viz::PlotSize& size) {
  auto clip = read_clip(input);
  note_unseen_skeleton(trained, clip, "plot-manifold");
  // One encode per frame gives both the manifold and the parameters.
  auto track = train::phase_track(trained, clip);
  auto manifold = manifold_of(track);
  // Raw features at the same frames as the manifold (the model's rate).
  auto at_model_rate = std::abs(clip.fps - track.fps) > 1e-9 ? data::resample(clip, track.fps) : clip;
  auto raw = viz::raw_motion_features(at_model_rate);
  const std::filesystem::path dir(a.out);
  const std::string stem = std::filesystem::path(input).stem().string();
  const auto pca_png = dir / (stem + "_manifold_pca.png");
  const auto phases_png = dir / (stem + "_phases.png");
  viz::plot_manifold_pca(manifold, raw, track.fps, stem + " (run " + std::filesystem::path(a.run).filename().string() + ")",
                         pca_png, size);
  viz::plot_phase_parameters(track.shift, track.amplitude, track.frequency, track.offset, track.fps,
                             stem + ": per-frame phase parameters", phases_png, size);
  auto pm = viz::pca(manifold, 3, false);
  auto pr = viz::pca(raw, 3, true);
  std::printf("wrote %s (PC1+PC2 explain %.0f%% of the manifold, %.0f%% of the raw features; %lld frames)\n",
              pca_png.string().c_str(), share(pm), share(pr), static_cast<long long>(manifold.size(0)));
  std::printf("wrote %s (%lld channels)\n", phases_png.string().c_str(), static_cast<long long>(track.shift.size(1)));
  return manifold;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("run", a->run, "run folder of a trained FunPhase model")->required();
  sub.add_option("inputs", a->inputs,
                 "BVH files, one clip each; with several (of any of the run's skeletons) also shared_manifold_pca.png, "
                 "all of them in one phase space")
      ->required();
  sub.add_option("--out", a->out, "folder for <name>_manifold_pca.png and <name>_phases.png (and shared_manifold_pca.png)")->required();
  sub.add_option("--size", a->size, "image size WIDTHxHEIGHT in pixels")->capture_default_str();
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  return [a] {
    const auto size = viz::parse_size(a->size, "--size");
    auto trained = train::load_trained_model(a->run, parse_device(a->device));
    std::vector<torch::Tensor> manifolds;
    std::vector<std::string> labels;
    for (const auto& input : a->inputs) {
      manifolds.push_back(plot_one(trained, *a, input, size));
      labels.push_back(std::filesystem::path(input).stem().string());
    }
    if (manifolds.size() < 2) return 0;
    const auto png = std::filesystem::path(a->out) / "shared_manifold_pca.png";
    auto p = viz::plot_shared_manifold(manifolds, labels,
                                       "One phase space: " + std::to_string(manifolds.size()) + " clips (run " +
                                           std::filesystem::path(a->run).filename().string() + ")",
                                       png, size);
    std::printf("wrote %s (%zu clips in one PCA; PC1+PC2 explain %.0f%%)\n", png.string().c_str(), manifolds.size(),
                share(p));
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("plot-manifold", "Plot a motion's phase manifold (PCA, paper Fig. 3) and phase parameters (PNG)", 90, setup);

}  // namespace funphase::cli::cmd_plot_manifold
