// funphase plot-training: loss, validation loss and learning rate of a run
// (RUN/log.jsonl) over steps, as PNG.
#include <cmath>
#include <cstdio>

#include "command.h"
#include "funphase/core/error.h"
#include "funphase/train/run.h"
#include "funphase/viz/plots.h"

namespace funphase::cli::cmd_plot_training {
namespace {

struct Args {
  std::string run, out, size = "1400x1000";
};

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("run", a->run, "run folder (or its log.jsonl)")->required();
  sub.add_option("--out", a->out, "PNG to write")->required();
  sub.add_option("--size", a->size, "image size WIDTHxHEIGHT in pixels")->capture_default_str();
  return [a] {
    const auto size = viz::parse_size(a->size, "--size");
    std::filesystem::path log(a->run);
    if (!std::filesystem::exists(log)) throw Error(a->run + ": no such run folder or log file");
    if (std::filesystem::is_directory(log)) log /= train::run_files::kLog;
    if (!std::filesystem::exists(log)) throw Error(log.string() + ": no training log (not a run folder?)");
    auto rows = viz::read_training_log(log);
    const auto name = std::filesystem::absolute(log).parent_path().filename().string();
    viz::plot_training_curves(rows, "training of " + name, a->out, size);
    int64_t val = 0;
    for (const auto& r : rows) val += std::isfinite(r.val_loss) ? 1 : 0;
    std::printf("wrote %s (%zu logged steps up to step %lld, %lld validations)\n", a->out.c_str(), rows.size(),
                static_cast<long long>(rows.back().step), static_cast<long long>(val));
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("plot-training", "Plot a run's training and validation loss and learning rate (PNG)", 92, setup);

}  // namespace funphase::cli::cmd_plot_training
