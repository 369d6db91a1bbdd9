// funphase eval: the paper's autoencoder tables (Table 1 reconstruction,
// with a PCA of each code size as the linear floor; Table 7 keyframe
// in-betweening) for several runs on the same held-out clips; writes
// results.md and results.json (docs/evaluation.md).
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "command.h"
#include "funphase/data/sources.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/progress.h"
#include "funphase/runtime/runtime.h"
#include "funphase/data/cache.h"
#include "funphase/eval/evaluation.h"
#include "funphase/eval/pca_method.h"

namespace funphase::cli::cmd_eval {
namespace {

// Table 7's window (paper supp. 9: "a fixed window of 50 frames").
constexpr int64_t kPaperInbetweenWindow = 50;

struct EvalArgs {
  std::string data, split = "test", out = "eval", device = "cpu", format = "auto", feet;
  std::vector<std::string> runs;
  int64_t max_clips = 0, window = 0, max_windows = 512;
  std::vector<int64_t> distances{25, 15, 10, 5};
  bool no_inbetween = false;
  bool no_pca = false;
  bool no_superres = false;
  std::vector<int64_t> pca;     // PCA sizes; empty: one per distinct code size of the runs
  int64_t pca_windows = eval::PcaOptions{}.max_fit_windows;
};

// A split every run must put the clips in, or nullopt for "all" (every clip
// of the folder, no split reproduced).
std::optional<data::Split> parse_split(const std::string& s) {
  if (s == "all") return std::nullopt;
  for (auto split : {data::Split::Train, data::Split::Val, data::Split::Test}) {
    if (s == data::split_name(split)) return split;
  }
  throw Error("--split: expected train, val, test or all, got '" + s + "'");
}

// The folder (and its format) a run was trained on that --data names (a run
// trained on several sources), else its first (or only) one; "" when it
// records none.
std::pair<std::string, std::string> trained_on_data(const eval::Method& m, const std::string& data) {
  const auto d = m.describe();
  for (const auto& s : d.value("data_sources", nlohmann::json::array()))
    if (data::normal_data_path(s.value("path", "")) == data::normal_data_path(data))
      return {s.value("path", ""), s.value("format", "auto")};
  return {d.value("data", std::string()), d.value("data_format", std::string())};
}

// --split all: the clips the PCA floor is fitted on are the runs' own
// training data (the folder and format their runs record), cut in time as
// the runs cut theirs; make_pca_floor then keeps the training split of them.
// `loaded` are the --data clips as loaded (uncut), reused when that is the
// same folder. Throws funphase::Error ending in "pass --no-pca" when the runs
// record no data, or different data, or cuts that differ.
std::vector<data::Clip> runs_training_clips(const std::vector<eval::Method*>& runs, const EvalArgs& a,
                                            const std::vector<data::Clip>& loaded) {
  std::string path, format;
  for (auto* m : runs) {
    auto [p, f] = trained_on_data(*m, a.data);
    if (f.empty()) f = "auto";
    if (p.empty())
      throw Error("--split all: " + m->run_dir().string() +
                  " records no training data, which the PCA floor is fitted on; pass --no-pca");
    if (path.empty()) {
      path = p;
      format = f;
    } else if (data::normal_data_path(p) != data::normal_data_path(path) || f != format) {
      throw Error("--split all: " + runs.front()->run_dir().string() + " was trained on " + path + " (" + format +
                  ") and " + m->run_dir().string() + " on " + p + " (" + f +
                  "), and the PCA floor is fitted on one run's training data; pass --no-pca or evaluate them separately");
    }
  }
  try {
    const auto cut = eval::runs_cut(runs);
    if (data::normal_data_path(path) == data::normal_data_path(a.data) && format == a.format) return data::split_clips_in_time(loaded, cut);
    data::LoadOptions load;
    load.format = data::parse_format(format);
    std::fprintf(stderr, "loading %s (the runs' training data, for the PCA floor)\n", path.c_str());
    return data::split_clips_in_time(data::load_clips_cached(path, load).clips, cut);
  } catch (const Error& e) {
    throw Error(std::string("--split all: the PCA floor is fitted on the runs' own training clips: ") + e.what() +
                "; pass --no-pca");
  }
}

std::vector<std::string> split_list(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// The command line as the process got it (Linux), else as parsed.
std::string command_line(const EvalArgs& a) {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string line;
  for (char c : raw) line += c == '\0' ? ' ' : c;
  while (!line.empty() && line.back() == ' ') line.pop_back();
  if (!line.empty()) return line;
  line = "funphase eval --data " + a.data + " --split " + a.split + " --out " + a.out + " --runs";
  for (const auto& r : a.runs) line += " " + r;
  return line;
}

// --pca against --no-pca, and the sizes --pca names.
void check_pca_sizes(const EvalArgs& a) {
  if (a.no_pca && !a.pca.empty()) throw Error("--pca and --no-pca: give one of them");
  for (int64_t k : a.pca) {
    if (k < 1) throw Error("--pca: component counts must be >= 1, got " + std::to_string(k));
  }
}

// The runs of --runs: `owned` keeps them alive, `methods` is what the
// evaluation takes.
struct LoadedRuns {
  std::vector<std::unique_ptr<eval::Method>> owned;
  std::vector<eval::Method*> methods;
};

LoadedRuns load_runs(const std::vector<std::string>& dirs, c10::Device device) {
  LoadedRuns runs;
  for (const auto& dir : dirs) {
    runs.owned.push_back(eval::load_method(dir, device));
    runs.methods.push_back(runs.owned.back().get());
  }
  return runs;
}

// The --data clips, cut in time as the runs cut theirs (whole with --split all).
std::vector<data::Clip> load_eval_clips(const EvalArgs& a, const std::vector<eval::Method*>& runs, bool all) {
  // Before the data: runs at different rates, or split differently, fail at once.
  eval::runs_fps(runs);
  // --split all reproduces no split, so the clips stay whole (uncut even for
  // runs split in time; docs/evaluation.md).
  const auto cut = all ? data::DatasetOptions{} : eval::runs_cut(runs);
  // A run's split is reproduced on this folder's clip list: only the folder
  // it was trained on gives back its held-out clips.
  for (auto* m : runs) {
    const auto trained_on = trained_on_data(*m, a.data).first;
    if (!all && !trained_on.empty() && data::normal_data_path(trained_on) != data::normal_data_path(a.data)) {
      std::fprintf(stderr, "warning: %s was trained on %s, not %s: its split is reproduced on this data's clips\n",
                   m->run_dir().c_str(), trained_on.c_str(), a.data.c_str());
    }
  }
  data::LoadOptions load;
  load.format = data::parse_format(a.format);
  std::fprintf(stderr, "loading %s\n", a.data.c_str());
  return data::split_clips_in_time(data::load_clips_cached(a.data, load).clips, cut);
}

// Table 7's window for --window `requested`.
int64_t inbetween_window_frames(int64_t requested, const std::vector<eval::Method*>& runs) {
  // A model asked for more frames than its own window decodes times it never
  // saw: Table 7's window is at most the shortest run's (the paper's 50
  // frames sit inside its 60-frame windows).
  if (requested == 1) throw Error("--window must be 0 (automatic) or at least 2 frames");
  if (requested > 0) return requested;
  int64_t window = kPaperInbetweenWindow;
  for (auto* m : runs) {
    if (!m->funphase_model()) continue;  // DeepPhase and PCA get no Table 7 row
    const int64_t own = m->dataset_options().window_frames;
    if (own > 0) window = std::min(window, own);
  }
  return window;
}

eval::EvalOptions eval_options(const EvalArgs& a, std::optional<data::Split> split,
                               const std::vector<eval::Method*>& runs) {
  eval::EvalOptions options;
  options.split = split.value_or(data::Split::Test);  // unused with --split all
  options.max_clips = a.max_clips;
  options.foot_patterns = split_list(a.feet);
  options.keyframe_distances = a.distances;
  options.inbetween_window = inbetween_window_frames(a.window, runs);
  options.inbetween_max_windows = a.max_windows;
  options.inbetween = !a.no_inbetween;
  options.superres = !a.no_superres;
  return options;
}

// The clips the tables are computed on (indices into the loaded clips), and
// which they are, in words, for stderr and the preamble.
struct ClipSelection {
  std::vector<int64_t> selected;
  std::string which;
};

ClipSelection select_clips(const EvalArgs& a, std::optional<data::Split> split,
                           const std::vector<eval::Method*>& runs, const std::vector<data::Clip>& clips) {
  ClipSelection s;
  if (!split) {  // --split all
    s.selected = eval::every_clip(clips, a.max_clips);
    s.which = "all " + std::to_string(clips.size()) + " clips (no split reproduced)";
    if (s.selected.size() < clips.size()) s.which += ", " + std::to_string(s.selected.size()) + " of them spread evenly";
  } else {
    s.selected = eval::common_clips(runs, clips, *split, a.max_clips);
    s.which = std::to_string(s.selected.size()) + " of " + std::to_string(clips.size()) + " clips are in the " +
              a.split + " split of every run";
  }
  std::fprintf(stderr, "%s\n", s.which.c_str());
  return s;
}

// The linear floor: a PCA of each code size, fitted on a run's training windows.
std::vector<std::unique_ptr<eval::PcaMethod>> fit_pca_floor(const EvalArgs& a, const std::vector<eval::Method*>& runs,
                                                            const std::vector<data::Clip>& clips, bool all) {
  std::vector<std::unique_ptr<eval::PcaMethod>> floors;
  if (a.no_pca) return floors;
  eval::PcaOptions pca_options;
  pca_options.max_fit_windows = a.pca_windows;
  std::fprintf(stderr, "fitting the PCA floor on the runs' training windows\n");
  floors = all ? eval::make_pca_floor(runs, runs_training_clips(runs, a, clips), a.pca, pca_options)
               : eval::make_pca_floor(runs, clips, a.pca, pca_options);
  for (const auto& f : floors) {
    const auto d = f->describe();
    for (const auto& t : d["topologies"]) {
      std::fprintf(stderr, "%s: %lld components of %lld numbers from %lld of %lld training windows of %s\n",
                   f->label().c_str(), static_cast<long long>(t["components"].get<int64_t>()),
                   static_cast<long long>(t["feature_numbers"].get<int64_t>()),
                   static_cast<long long>(t["fit_windows"].get<int64_t>()),
                   static_cast<long long>(t["train_windows"].get<int64_t>()),
                   d["fitted_like"].get<std::string>().c_str());
    }
  }
  return floors;
}

// eval::evaluate with its progress bars on stderr and in <out>/eval.log.
eval::EvalResults evaluate_with_log(const std::vector<eval::Method*>& rows, const std::vector<data::Clip>& clips,
                                    const std::vector<int64_t>& selected, const eval::EvalOptions& options,
                                    const std::string& out) {
  std::filesystem::create_directories(out);
  const auto log_path = std::filesystem::path(out) / "eval.log";
  std::FILE* log = std::fopen(log_path.c_str(), "w");
  if (!log) throw Error(log_path.string() + ": cannot write the log");
  std::map<std::string, std::pair<std::unique_ptr<Progress>, std::unique_ptr<Progress>>> bars;
  auto progress = [&](const std::string& what, int64_t done, int64_t total) {
    auto& bar = bars[what];
    if (!bar.first) {
      bar.first = std::make_unique<Progress>(what, 0, total, stderr, 1);
      bar.second = std::make_unique<Progress>(what, 0, total, log, 1);
    }
    if (done >= total) {
      bar.first->finish();
      bar.second->finish();
    } else if (done > 0) {
      bar.first->update(done - 1, "");
      bar.second->update(done - 1, "");
    }
  };
  eval::EvalResults results;
  try {
    results = eval::evaluate(rows, clips, selected, options, progress);
  } catch (...) {
    std::fclose(log);
    throw;
  }
  std::fclose(log);
  return results;
}

// results.json: the results, and the command, data, runs and PCA floor they come from.
nlohmann::json results_document(const eval::EvalResults& results, const EvalArgs& a,
                                const std::vector<eval::Method*>& runs,
                                const std::vector<std::unique_ptr<eval::PcaMethod>>& floors) {
  nlohmann::json run_list = nlohmann::json::array();
  for (auto* m : runs) run_list.push_back(m->describe());
  nlohmann::json pca = nlohmann::json::array();
  for (const auto& f : floors) pca.push_back(f->describe());
  std::time_t now = std::time(nullptr);
  char when[32];
  std::strftime(when, sizeof(when), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  auto doc = eval::results_json(results);
  doc["command"] = command_line(a);
  doc["data"] = data::normal_data_path(a.data);
  doc["split"] = a.split;
  doc["runs"] = run_list;
  doc["pca"] = pca;
  doc["created"] = when;
  return doc;
}

// The preamble's paragraph on the PCA-K rows: `pca` as results.json has it.
std::string pca_floor_paragraph(const nlohmann::json& pca) {
  std::ostringstream pre;
  pre << "\nPCA-K rows are the linear floor: a PCA autoencoder of the same windows (the model input: canonical 6D "
         "rotations and normalised root) with K numbers per window, fitted on the training windows of a run:\n\n";
  for (const auto& p : pca) {
    pre << "- " << p["label"].get<std::string>() << ": like `" << p["fitted_like"].get<std::string>() << "`";
    for (const auto& t : p["topologies"]) {
      pre << ", " << t["fit_windows"].get<int64_t>() << " windows of " << t["feature_numbers"].get<int64_t>()
          << " numbers";
      if (!t["explained_variance"].is_null()) {
        char share[32];
        std::snprintf(share, sizeof(share), "%.1f", 100 * t["explained_variance"].get<double>());
        pre << ", " << share << " % of their variance";
      }
    }
    pre << "\n";
  }
  return pre.str();
}

// results.md's text before the tables: the command, the clips, the runs and
// the PCA floor, from `doc` (results.json).
std::string results_preamble(const nlohmann::json& doc, const eval::EvalResults& results, const EvalArgs& a,
                             bool all, const std::string& which) {
  std::ostringstream pre;
  pre << "# Evaluation\n\n`" << doc["command"].get<std::string>() << "`\n\nData: `" << doc["data"].get<std::string>()
      << "`, ";
  if (all) {
    pre << which << "; whether any run trained on them is the user's to vouch for";
  } else {
    pre << a.split << " split of every run (" << results.clips.size() << " clips)";
  }
  pre << ". Runs:\n\n";
  for (const auto& r : doc["runs"]) {
    pre << "- " << r["label"].get<std::string>() << ": `" << r["dir"].get<std::string>() << "`, step "
        << r["step"].get<int64_t>() << ", seed " << r["seed"].get<uint64_t>() << "\n";
  }
  if (!doc["pca"].empty()) pre << pca_floor_paragraph(doc["pca"]);
  pre << "\n";
  return pre.str();
}

// Writes results.json and results.md into `out` and prints the tables.
void write_results(const std::string& out, const nlohmann::json& doc, const std::string& md) {
  const auto md_path = std::filesystem::path(out) / "results.md";
  const auto json_path = std::filesystem::path(out) / "results.json";
  write_text_atomically(json_path, doc.dump(2) + "\n");
  write_text_atomically(md_path, md);
  std::printf("%s", md.c_str());
  std::printf("wrote %s and %s\n", md_path.c_str(), json_path.c_str());
}

int run(const EvalArgs& a) {
  check_pca_sizes(a);
  const auto split = parse_split(a.split);
  const bool all = !split.has_value();  // --split all: every clip, no split reproduced
  const auto device = parse_device(a.device);
  // Runs first: a wrong folder fails before the data is read.
  const auto loaded_runs = load_runs(a.runs, device);
  const auto& runs = loaded_runs.methods;
  const auto clips = load_eval_clips(a, runs, all);
  const auto options = eval_options(a, split, runs);
  const auto selection = select_clips(a, split, runs, clips);
  const auto floors = fit_pca_floor(a, runs, clips, all);
  std::vector<eval::Method*> rows = runs;
  for (const auto& f : floors) rows.push_back(f.get());
  const auto results = evaluate_with_log(rows, clips, selection.selected, options, a.out);
  const auto doc = results_document(results, a, runs, floors);
  write_results(a.out, doc, eval::results_markdown(results, results_preamble(doc, results, a, all, selection.which)));
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<EvalArgs>();
  sub.add_option("--data", a->data, "motion folder (or \"synthetic\"), split as each run's dataset was")->required();
  sub.add_option("--runs", a->runs, "run folders to compare (FunPhase, Function AE, DeepPhase)")->required();
  sub.add_option("--split", a->split,
                 "train, val or test: clips in this split of every run; all: every clip of --data, no split "
                 "reproduced (new recordings no run saw)")
      ->capture_default_str();
  sub.add_option("--out", a->out, "folder for results.md, results.json and eval.log")->capture_default_str();
  sub.add_option("--max-clips", a->max_clips, "at most this many clips, spread evenly (0: all)")->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub.add_option("--feet", a->feet, "foot joint name patterns, comma-separated (default: auto)");
  sub.add_option("--distances", a->distances, "keyframe distances of the in-betweening table")->delimiter(',')
      ->capture_default_str();
  sub.add_option("--window", a->window,
                 "in-betweening window in frames (0: the paper's 50, or the shortest run window if shorter)")->capture_default_str()
      ->check(CLI::Range(int64_t{0}, int64_t{100000}));
  sub.add_option("--max-windows", a->max_windows, "at most this many in-betweening windows")->capture_default_str();
  sub.add_flag("--no-inbetween", a->no_inbetween, "skip the in-betweening table");
  sub.add_flag("--no-pca", a->no_pca, "no PCA rows (the linear floor) in the reconstruction table");
  sub.add_flag("--no-superres", a->no_superres,
               "skip the super-resolution table (clips at a multiple of the runs' rate, decoded at their own)");
  sub.add_option("--pca", a->pca,
                 "PCA rows with these numbers per window, comma-separated, fitted like the first run "
                 "(default: one per distinct code size of the runs, each fitted like the first run with it)")
      ->delimiter(',');
  sub.add_option("--pca-windows", a->pca_windows, "training windows each PCA is fitted on, spread evenly (0: all)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_option("--format", a->format, "dataset format (auto, bandai, 100style, dog, generic)")->capture_default_str();
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  sub.footer(
      "The reconstruction table gets PCA-K rows, the linear floor: a PCA autoencoder of the run's own windows (canonical\n"
      "6D rotations and normalised root) with K numbers per window, as many as a run's code holds (FunPhase and DeepPhase\n"
      "4C, Function AE C x latent length), fitted on that run's training windows only (docs/evaluation.md).\n"
      "Table 1 is scored at the runs' own frame rate (the clips are resampled to it; all runs must share one). Clips\n"
      "whose rate is a multiple m >= 2 of it also get a super-resolution table: decoded at their own rate, error on\n"
      "the frames of the runs' grid and between them, ACL at that rate (--no-superres skips it).");
  return [a] { return run(*a); };
}

}  // namespace

FUNPHASE_COMMAND("eval", "Autoencoder comparison of runs on held-out clips (paper Tables 1 and 7)", 48, setup);

}  // namespace funphase::cli::cmd_eval
