// Method adapters: each kind of trained run behind eval::Method.
#include "funphase/eval/methods.h"

#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "funphase/core/error.h"
#include "funphase/data/resample.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/deepphase_run.h"
#include "funphase/train/run_folder.h"
#include "funphase/train/run.h"


namespace funphase::eval {
namespace {

// Every folder a run was trained on, in order (the first is "data"), with its format.
nlohmann::json source_paths(const std::vector<data::DataSource>& sources) {
  auto out = nlohmann::json::array();
  for (const auto& s : sources) out.push_back({{"path", s.path}, {"format", s.format}});
  return out;
}

// What results.json records of every trained-run method: the run, its
// training and the data it saw, so a table row can be traced to its run.
nlohmann::json describe_run(const Method& m, int64_t step, const train::TrainOptions& train, uint64_t split_seed,
                            double fps, int64_t window_frames, const std::vector<data::DataSource>& sources) {
  return {{"dir", m.run_dir().string()},
          {"method", m.name()},
          {"label", m.label()},
          {"channels", m.channels()},
          {"code_numbers", m.code_numbers()},
          {"step", step},
          {"steps", train.steps},
          {"seed", train.seed},
          {"split_seed", split_seed},
          {"fps", fps},
          {"window_frames", window_frames},
          {"data", sources.empty() ? std::string() : sources.front().path},
          {"data_format", sources.empty() ? std::string("auto") : sources.front().format},
          {"data_sources", source_paths(sources)}};
}


class FunPhaseMethod : public Method {
 public:
  explicit FunPhaseMethod(train::TrainedModel trained) : trained_(std::move(trained)) {}
  std::string name() const override { return trained_.config.model.use_phase ? "FunPhase" : "Function AE"; }
  int64_t channels() const override { return trained_.config.model.channels; }
  // FunPhase: (s, a, f, b) per channel; Function AE: the bottleneck [C, N].
  int64_t code_numbers() const override {
    const auto& m = trained_.config.model;
    return m.use_phase ? 4 * m.channels : m.channels * m.latent_length;
  }
  const std::filesystem::path& run_dir() const override { return trained_.dir; }
  std::vector<data::Split> split_of(const std::vector<data::Clip>& clips) const override {
    return data::split_clips(clips, trained_.meta.options);
  }
  const data::DatasetOptions& dataset_options() const override { return trained_.meta.options; }
  // The encoder reads the clip at the run's rate; the decoder is queried at the clip's.
  bool decodes_any_rate() const override { return true; }
  data::Clip reconstruct(const data::Clip& clip) override {
    auto code = train::encode_clip(trained_, clip);
    auto out = train::decode_clip(trained_, code, clip.skeleton, clip.fps);
    out.name = clip.name;
    out.labels = clip.labels;
    return out;
  }
  train::TrainedModel* funphase_model() override { return &trained_; }
  nlohmann::json describe() const override {
    return describe_run(*this, trained_.step, trained_.config.train, trained_.meta.options.seed,
                        trained_.meta.options.fps, trained_.meta.options.window_frames, trained_.config.sources);
  }

 private:
  train::TrainedModel trained_;
};

// DeepPhase's Periodic Autoencoder (train/deepphase_run.h): whole clips at
// the model's rate, resampled back to the clip's own rate so every method is
// scored on the same frames.
class DeepPhaseMethod : public Method {
 public:
  explicit DeepPhaseMethod(train::TrainedDeepPhase trained) : trained_(std::move(trained)) {}
  std::string name() const override { return "DeepPhase"; }
  int64_t channels() const override { return trained_.config.model.channels; }
  // (s, a, f, b) per channel and window.
  int64_t code_numbers() const override { return 4 * trained_.config.model.channels; }
  const std::filesystem::path& run_dir() const override { return trained_.dir; }
  std::vector<data::Split> split_of(const std::vector<data::Clip>& clips) const override {
    return data::split_clips(clips, trained_.meta.options);
  }
  const data::DatasetOptions& dataset_options() const override { return trained_.meta.options; }
  // The PAE's own rate (its dataset's --fps, or the one rate of its clips).
  double model_fps() const override { return trained_.fps(); }
  data::Clip reconstruct(const data::Clip& clip) override {
    auto out = train::deepphase_reconstruct_clip(trained_, clip);
    if (std::abs(out.fps - clip.fps) > 1e-9) out = data::resample(out, clip.fps);
    out.name = clip.name;
    out.labels = clip.labels;
    return out;
  }
  nlohmann::json describe() const override {
    return describe_run(*this, trained_.step, trained_.config.train, trained_.meta.options.seed, trained_.fps(),
                        trained_.window_frames(), trained_.config.sources);
  }

 private:
  train::TrainedDeepPhase trained_;
};

}  // namespace

std::string Method::label() const { return name() + "-" + std::to_string(channels()) + "C"; }

std::unique_ptr<Method> make_funphase_method(train::TrainedModel trained) {
  return std::make_unique<FunPhaseMethod>(std::move(trained));
}

std::unique_ptr<Method> load_method(const std::filesystem::path& dir, torch::Device device) {
  if (train::RunFolder(dir).kind() == train::RunKind::DeepPhase) {
    return std::make_unique<DeepPhaseMethod>(train::load_trained_deepphase(dir, device));
  }
  return make_funphase_method(train::load_trained_model(dir, device));
}

}  // namespace funphase::eval
