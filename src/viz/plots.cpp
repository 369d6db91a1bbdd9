#include "funphase/viz/plots.h"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/motion/rotation.h"
#include "funphase/viz/process.h"

namespace funphase::viz {
namespace fs = std::filesystem;

Pca pca(const torch::Tensor& x_in, int64_t k, bool standardize) {
  TORCH_CHECK(x_in.dim() == 2, "pca expects [T, D]");
  const int64_t T = x_in.size(0), D = x_in.size(1);
  if (T < 2) throw Error("PCA needs at least 2 samples, got " + std::to_string(T));
  if (!torch::isfinite(x_in).all().item<bool>()) throw Error("PCA input has non-finite values");
  k = std::min({k, T, D});
  torch::NoGradGuard no_grad;
  auto x = x_in.to(torch::kFloat64).cpu();
  Pca p;
  p.mean = x.mean(0);
  auto centred = x - p.mean;
  p.scale = torch::ones({D}, torch::kFloat64);
  if (standardize) {
    auto sd = centred.pow(2).sum(0).div(T - 1).sqrt();
    // Constant columns carry no variance; dividing by ~0 would invent some.
    p.scale = torch::where(sd > 1e-12, sd, torch::ones_like(sd));
    centred = centred / p.scale;
  }
  // Eigen-decomposition of the D x D covariance (symmetric: eigh is exact and
  // identical in LibTorch 1.13 and 2.x).
  auto cov = centred.t().matmul(centred) / static_cast<double>(T - 1);
  auto eig = torch::linalg_eigh(cov, "L");  // ATen's name: torch::linalg:: left the C++ API in 2.x
  auto values = std::get<0>(eig).flip(0).clamp_min(0);   // descending
  auto vectors = std::get<1>(eig).flip(1);                // columns match
  auto comps = vectors.slice(1, 0, k).t().contiguous();   // [k, D]
  // Eigenvectors have arbitrary sign: fix it so plots are reproducible.
  auto argmax = comps.abs().argmax(1);
  auto signs = comps.gather(1, argmax.unsqueeze(1)).sign().squeeze(1);
  signs = torch::where(signs == 0, torch::ones_like(signs), signs);
  p.components = comps * signs.unsqueeze(1);
  p.variance = values.slice(0, 0, k).contiguous();
  const double total = values.sum().item<double>();
  p.explained = total > 0 ? p.variance / total : torch::zeros_like(p.variance);
  p.projected = centred.matmul(p.components.t());
  return p;
}

PlotSize parse_size(const std::string& text, const std::string& option) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 32 ||
      h < 32 || w > 10000 || h > 10000) {
    throw Error(option + ": '" + text + "' is not WIDTHxHEIGHT in pixels (32 to 10000 each)");
  }
  return {w, h};
}

torch::Tensor raw_motion_features(const data::Clip& clip) {
  data::validate_clip(clip);
  auto rot6d = motion::matrix_to_6d(motion::quat_to_matrix(clip.rotations));  // [T, J, 6]
  return torch::cat({clip.root_positions.to(torch::kFloat32), rot6d.flatten(1).to(torch::kFloat32)}, 1);
}

namespace {

// A temporary folder for gnuplot's data and script, removed on scope exit.
struct TempDir {
  fs::path path;
  TempDir() {
    static std::atomic<int> counter{0};
    path = fs::temp_directory_path() /
           ("funphase_plot_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// gnuplot single-quoted string: '' stands for one quote, nothing else is special.
std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "''";
    else if (c == '\n') out += ' ';
    else out += c;
  }
  return out + "'";
}

void write_columns(const fs::path& file, const std::vector<torch::Tensor>& columns) {
  std::ofstream out(file);
  const int64_t T = columns.front().size(0);
  std::vector<torch::Tensor> cols;
  for (const auto& c : columns) cols.push_back(c.to(torch::kFloat64).contiguous().cpu());
  char buf[64];
  for (int64_t t = 0; t < T; ++t) {
    for (size_t i = 0; i < cols.size(); ++i) {
      double v = cols[i].data_ptr<double>()[t];
      if (std::isfinite(v)) std::snprintf(buf, sizeof buf, "%s%.9g", i ? " " : "", v);
      else std::snprintf(buf, sizeof buf, "%sNaN", i ? " " : "");
      out << buf;
    }
    out << "\n";
  }
  if (!out) throw Error(file.string() + ": cannot write plot data");
}

std::string header(const fs::path& tmp_png, const PlotSize& size) {
  if (size.width < 64 || size.height < 64 || size.width > 10000 || size.height > 10000) {
    throw Error("plot size " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                " out of range (64 to 10000 pixels)");
  }
  std::ostringstream s;
  s << "set terminal pngcairo noenhanced size " << size.width << "," << size.height
    << " font 'DejaVu Sans,11' linewidth 1.5 background '#ffffff'\n"
    << "set output " << quote(tmp_png.string()) << "\n"
    << "set grid lc rgb '#dddddd'\n"
    << "set palette defined (0 '#440154', 0.25 '#3b528b', 0.5 '#21918c', 0.75 '#5ec962', 1 '#fde725')\n";
  return s.str();
}

// Runs `script` (which must end by writing `tmp_png`), then renames the PNG
// over `png`.
void render(const std::string& script, const fs::path& dir, const fs::path& tmp_png, const fs::path& png) {
  const fs::path script_file = dir / "plot.gp";
  write_text_atomically(script_file, script + "unset multiplot\nset output\n");
  try {
    run_program({"gnuplot", script_file.string()}, png.string(), "gnuplot-nox");
    if (!fs::exists(tmp_png) || fs::file_size(tmp_png) == 0) throw Error(png.string() + ": gnuplot wrote no image");
    fs::rename(tmp_png, png);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp_png, ec);
    throw;
  }
}

fs::path temp_png_for(const fs::path& png) {
  if (!png.parent_path().empty()) fs::create_directories(png.parent_path());
  return png.parent_path() / (png.filename().string() + ".tmp." + std::to_string(::getpid()) + ".png");
}

std::string percent(const torch::Tensor& explained, int64_t i) {
  if (i >= explained.size(0)) return "0%";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f%%", 100 * explained[i].item<double>());
  return buf;
}

}  // namespace

void plot_manifold_pca(const torch::Tensor& manifold, const torch::Tensor& raw, double fps, const std::string& title,
                       const fs::path& png, const PlotSize& size) {
  TORCH_CHECK(manifold.dim() == 2 && raw.dim() == 2 && manifold.size(0) == raw.size(0),
              "plot_manifold_pca: manifold [T, 2C] and raw [T, D] with the same T");
  const int64_t T = manifold.size(0);
  // The manifold is already (a sin, a cos) pairs in common units: plain PCA,
  // as in the paper. Raw features mix cm and radians: standardised.
  Pca pm = pca(manifold, 3, false), pr = pca(raw, 3, true);
  TempDir dir;
  auto time = torch::arange(T, torch::kFloat64) / fps;
  auto column = [&](const Pca& p, int64_t i) {
    return i < p.projected.size(1) ? p.projected.select(1, i) : torch::zeros({T}, torch::kFloat64);
  };
  write_columns(dir.path / "manifold.dat", {time, column(pm, 0), column(pm, 1), column(pm, 2)});
  write_columns(dir.path / "raw.dat", {time, column(pr, 0), column(pr, 1), column(pr, 2)});
  const fs::path tmp = temp_png_for(png);
  std::ostringstream s;
  s << header(tmp, size) << "set multiplot layout 2,2 title " << quote(title) << "\n"
    << "set cblabel 'time (s)'\nset xlabel 'PC1'\nset ylabel 'PC2'\nset zlabel 'PC3'\n"
    << "set view 60,35\n";
  auto panel = [&](const std::string& name, const std::string& file, const Pca& p) {
    s << "set size ratio -1\n"
      << "set title " << quote(name + ": PC1-PC2 (" + percent(p.explained, 0) + " + " + percent(p.explained, 1) +
                               " of the variance)")
      << "\n"
      << "plot " << quote(file) << " using 2:3:1 with lines lc palette lw 2 notitle\n"
      << "set size ratio 0\n"
      << "set title " << quote(name + ": PC1-PC2-PC3 (3D; PC3 " + percent(p.explained, 2) + ")") << "\n"
      << "splot " << quote(file) << " using 2:3:4:1 with lines lc palette lw 2 notitle\n";
  };
  panel("Phase manifold", (dir.path / "manifold.dat").string(), pm);
  panel("Raw motion features (standardised)", (dir.path / "raw.dat").string(), pr);
  render(s.str(), dir.path, tmp, png);
}

Pca plot_shared_manifold(const std::vector<torch::Tensor>& manifolds, const std::vector<std::string>& labels,
                         const std::string& title, const fs::path& png, const PlotSize& size) {
  if (manifolds.size() < 2 || labels.size() != manifolds.size())
    throw Error("a shared manifold plot needs two clips or more, each with a label");
  for (const auto& m : manifolds)
    if (m.dim() != 2 || m.size(1) != manifolds.front().size(1))
      throw Error("a shared manifold plot needs manifolds [T, 2C] of one channel count");
  Pca p = pca(torch::cat(manifolds, 0), 3, false);
  TempDir dir;
  std::vector<std::string> files;
  int64_t first = 0;
  for (size_t i = 0; i < manifolds.size(); ++i) {
    const int64_t T = manifolds[i].size(0);
    auto rows = p.projected.slice(0, first, first + T);
    auto column = [&](int64_t c) { return c < rows.size(1) ? rows.select(1, c) : torch::zeros({T}, torch::kFloat64); };
    files.push_back((dir.path / ("clip" + std::to_string(i) + ".dat")).string());
    write_columns(files.back(), {column(0), column(1), column(2)});
    first += T;
  }
  const fs::path tmp = temp_png_for(png);
  std::ostringstream s;
  s << header(tmp, size) << "set multiplot layout 1,2 title " << quote(title) << "\n"
    << "set xlabel 'PC1'\nset ylabel 'PC2'\nset zlabel 'PC3'\nset view 60,35\nset key top left\n";
  auto plot = [&](const char* command, const char* columns) {
    s << command << " ";
    for (size_t i = 0; i < files.size(); ++i)
      s << (i ? ", " : "") << quote(files[i]) << " using " << columns << " with lines lw 2 lc " << i + 1
        << " title " << quote(labels[i]);
    s << "\n";
  };
  s << "set size ratio -1\nset title " << quote("PC1-PC2 (" + percent(p.explained, 0) + " + " + percent(p.explained, 1) +
                                                    " of the variance of all clips)") << "\n";
  plot("plot", "1:2");
  s << "set size ratio 0\nset title " << quote("PC1-PC2-PC3 (3D; PC3 " + percent(p.explained, 2) + ")") << "\n";
  plot("splot", "1:2:3");
  render(s.str(), dir.path, tmp, png);
  return p;
}

void plot_phase_parameters(const torch::Tensor& shift, const torch::Tensor& amplitude, const torch::Tensor& frequency,
                           const torch::Tensor& offset, double fps, const std::string& title, const fs::path& png,
                           const PlotSize& size) {
  TORCH_CHECK(shift.dim() == 2 && shift.sizes() == amplitude.sizes() && shift.sizes() == frequency.sizes() &&
                  shift.sizes() == offset.sizes(),
              "plot_phase_parameters: four [T, C] tensors");
  const int64_t T = shift.size(0), C = shift.size(1);
  TempDir dir;
  auto time = torch::arange(T, torch::kFloat64) / fps;
  const char* names[4] = {"shift", "amplitude", "frequency", "offset"};
  const torch::Tensor* params[4] = {&shift, &amplitude, &frequency, &offset};
  for (int i = 0; i < 4; ++i) {
    std::vector<torch::Tensor> cols{time};
    for (int64_t c = 0; c < C; ++c) cols.push_back(params[i]->select(1, c));
    write_columns(dir.path / (std::string(names[i]) + ".dat"), cols);
  }
  const fs::path tmp = temp_png_for(png);
  std::ostringstream s;
  s << header(tmp, size) << "set multiplot layout 4,1 title " << quote(title) << "\n"
    << "set key outside right top vertical maxrows 16\nset xrange [0:" << (T > 1 ? (T - 1) / fps : 1.0) << "]\n";
  const char* ylabels[4] = {"phase shift s (cycles)", "amplitude a", "frequency f", "offset b"};
  for (int i = 0; i < 4; ++i) {
    s << "set ylabel " << quote(ylabels[i]) << "\n"
      << (i == 3 ? "set xlabel 'time (s)'\n" : "unset xlabel\n")
      << (i == 0 ? "set yrange [-0.5:0.5]\n" : "set autoscale y\n")
      << "plot for [c=2:" << C + 1 << "] " << quote((dir.path / (std::string(names[i]) + ".dat")).string())
      << " using 1:c "
      // The shift wraps at +-0.5 cycles: points, not lines that jump across.
      << (i == 0 ? "with points pt 7 ps 0.35" : "with lines lw 1.5") << " title sprintf('ch %d', c-2)\n";
  }
  render(s.str(), dir.path, tmp, png);
}

std::vector<TrainingLogRow> read_training_log(const fs::path& log_jsonl) {
  std::istringstream in(read_file(log_jsonl));
  std::vector<TrainingLogRow> rows;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  int64_t line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const std::exception& e) {
      throw InputError(log_jsonl.string(), line_no, "malformed JSON line");
    }
    if (!j.is_object() || !j.contains("step") || !j["step"].is_number_integer()) {
      throw InputError(log_jsonl.string(), line_no, "a log line needs an integer 'step'");
    }
    auto num = [&](const char* key) { return j.contains(key) && j[key].is_number() ? j[key].get<double>() : nan; };
    rows.push_back({j["step"].get<int64_t>(), num("loss"), num("val_loss"), num("lr")});
  }
  if (rows.empty()) throw InputError(log_jsonl.string(), 0, "no logged steps");
  return rows;
}

void plot_training_curves(const std::vector<TrainingLogRow>& rows, const std::string& title, const fs::path& png,
                          const PlotSize& size) {
  TempDir dir;
  std::ofstream train(dir.path / "train.dat"), val(dir.path / "val.dat");
  bool any_train = false, any_val = false, any_lr = false, positive = true;
  for (const auto& r : rows) {
    if (std::isfinite(r.loss) || std::isfinite(r.lr)) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%lld %.9g %.9g\n", static_cast<long long>(r.step), r.loss, r.lr);
      train << (std::isfinite(r.loss) ? buf : "") ;
      any_train |= std::isfinite(r.loss);
      any_lr |= std::isfinite(r.lr);
      positive &= !std::isfinite(r.loss) || r.loss > 0;
    }
    if (std::isfinite(r.val_loss)) {
      val << r.step << " " << r.val_loss << "\n";
      any_val = true;
      positive &= r.val_loss > 0;
    }
  }
  train.close();
  val.close();
  if (!any_train && !any_val) throw Error(png.string() + ": the log has no loss values to plot");
  const fs::path tmp = temp_png_for(png);
  const std::string tf = quote((dir.path / "train.dat").string()), vf = quote((dir.path / "val.dat").string());
  std::ostringstream s;
  s << header(tmp, size) << "set multiplot layout 2,1 title " << quote(title) << "\n"
    << "set key top right\nset xlabel 'step'\n"
    << "set size 1,0.62\nset origin 0,0.33\n"
    << (positive ? "set logscale y\n" : "") << "set ylabel 'loss (Eq. 8)'\nset title 'loss'\nplot ";
  if (any_train) s << tf << " using 1:2 with lines lw 1.5 lc rgb '#1f77b4' title 'training loss'";
  if (any_val) s << (any_train ? ", " : "") << vf << " using 1:2 with linespoints pt 7 ps 0.8 lw 2 lc rgb '#d62728' title 'validation loss'";
  s << "\nunset logscale y\nset size 1,0.3\nset origin 0,0.02\nset title 'learning rate'\nset ylabel 'lr'\n"
    << "set format y '%.1e'\n";
  if (any_lr) s << "plot " << tf << " using 1:3 with lines lw 1.5 lc rgb '#2ca02c' title 'learning rate'\n";
  render(s.str(), dir.path, tmp, png);
}

}  // namespace funphase::viz
