#include "funphase/viz/stick_video.h"

#include <unistd.h>

#include <algorithm>
#include <cairo.h>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/sides.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "funphase/viz/process.h"

namespace funphase::viz {
namespace fs = std::filesystem;

namespace {

constexpr double kAzimuth = 35.0 * M_PI / 180.0;
constexpr double kElevation = 15.0 * M_PI / 180.0;

// -1 left, 1 right, 0 midline: training's reading of joint names (sides.h).
int side_of(const std::string& name) {
  switch (data::sided_name(name).side) {
    case data::Side::Left: return -1;
    case data::Side::Right: return 1;
    default: return 0;
  }
}

// A motion's frames projected once: screen (x, y, depth) per frame and joint.
struct Projected {
  int64_t frames = 0, joints = 0;
  std::vector<double> xyz;  // [T, J, 3] screen coordinates, cm
  double ymin = 0, ymax = 0, xmin = 0, xmax = 0;
  double half_width = 0;    // largest |x_j - x_root| over all frames
  double body_top = 0, body_bottom = 0;  // extreme y_j - y_root over all frames
  double ground = 0;        // lowest world y of any joint (cm)
  std::vector<double> root_world;  // [T, 3]
};

Projected project(const StickMotion& m) {
  Projected p;
  auto pos = m.positions.to(torch::kFloat64).contiguous().cpu();
  p.frames = pos.size(0);
  p.joints = pos.size(1);
  const double* d = pos.data_ptr<double>();
  p.xyz.resize(static_cast<size_t>(p.frames * p.joints * 3));
  p.root_world.resize(static_cast<size_t>(p.frames * 3));
  p.ymin = p.xmin = std::numeric_limits<double>::infinity();
  p.ymax = p.xmax = -std::numeric_limits<double>::infinity();
  p.ground = std::numeric_limits<double>::infinity();
  for (int64_t t = 0; t < p.frames; ++t) {
    const double* root = d + t * p.joints * 3;
    std::copy(root, root + 3, p.root_world.begin() + t * 3);
    const ScreenPoint r = project_three_quarter(root[0], root[1], root[2]);
    for (int64_t j = 0; j < p.joints; ++j) {
      const double* q = d + (t * p.joints + j) * 3;
      const ScreenPoint s = project_three_quarter(q[0], q[1], q[2]);
      double* o = p.xyz.data() + (t * p.joints + j) * 3;
      o[0] = s.x;
      o[1] = s.y;
      o[2] = s.depth;
      p.ymin = std::min(p.ymin, s.y);
      p.ymax = std::max(p.ymax, s.y);
      p.xmin = std::min(p.xmin, s.x);
      p.xmax = std::max(p.xmax, s.x);
      p.half_width = std::max(p.half_width, std::abs(s.x - r.x));
      p.body_top = std::max(p.body_top, s.y - r.y);
      p.body_bottom = std::min(p.body_bottom, s.y - r.y);
      p.ground = std::min(p.ground, q[1]);
    }
  }
  return p;
}

struct Layout {
  double scale = 1;  // pixels per cm
  std::vector<bool> follow;
  std::vector<double> centre_x, centre_y;
  double top_margin = 0, bottom_margin = 0;
};

Layout layout(const std::vector<Projected>& projected, const VideoOptions& o) {
  Layout l;
  l.top_margin = std::max(18.0, o.height * 0.07);
  l.bottom_margin = std::max(16.0, o.height * 0.06);
  const double usable_h = (o.height - l.top_margin - l.bottom_margin) * 0.92;
  const double usable_w = o.panel_width * 0.9;
  l.scale = std::numeric_limits<double>::infinity();
  // The scale fits the body (relative to its root), not the path walked, so
  // figures stay large; panels whose whole path does not fit follow the root.
  for (const auto& p : projected) {
    const double h = std::max(1.0, p.body_top - p.body_bottom);
    const double w = std::max(1.0, 2 * p.half_width);
    l.scale = std::min({l.scale, usable_h / h, usable_w / w});
  }
  for (const auto& p : projected) {
    const bool fits = (p.xmax - p.xmin) * l.scale <= usable_w && (p.ymax - p.ymin) * l.scale <= usable_h;
    l.follow.push_back(!fits);
    // Fixed: the centre of everything drawn. Following: an offset from the
    // root's screen position to the body's centre.
    l.centre_x.push_back(fits ? 0.5 * (p.xmin + p.xmax) : 0.0);
    l.centre_y.push_back(fits ? 0.5 * (p.ymin + p.ymax) : 0.5 * (p.body_top + p.body_bottom));
  }
  return l;
}

// Joint positions of `p` at time `t` seconds (screen and world root).
void sample(const Projected& p, double fps, double t, std::vector<double>& out, double root_world[3]) {
  const double u = std::clamp(t * fps, 0.0, static_cast<double>(p.frames - 1));
  const int64_t i0 = static_cast<int64_t>(std::floor(u));
  const int64_t i1 = std::min(i0 + 1, p.frames - 1);
  const double w = u - static_cast<double>(i0);
  out.resize(static_cast<size_t>(p.joints * 3));
  for (int64_t k = 0; k < p.joints * 3; ++k) {
    out[k] = (1 - w) * p.xyz[i0 * p.joints * 3 + k] + w * p.xyz[i1 * p.joints * 3 + k];
  }
  for (int k = 0; k < 3; ++k) root_world[k] = (1 - w) * p.root_world[i0 * 3 + k] + w * p.root_world[i1 * 3 + k];
}

struct Renderer {
  const std::vector<StickMotion>& motions;
  VideoOptions options;
  std::vector<Projected> projected;
  Layout lay;
  int width, height;

  Renderer(const std::vector<StickMotion>& m, const VideoOptions& o) : motions(m), options(o) {
    if (m.empty()) throw Error("render: no motions to draw");
    if (!(o.fps > 0) || o.panel_width < 32 || o.height < 32 || o.panel_width > 8192 || o.height > 8192) {
      throw Error("render: fps must be > 0 and sizes 32 to 8192 pixels");
    }
    for (const auto& s : m) {
      TORCH_CHECK(s.positions.dim() == 3 && s.positions.size(2) == 3 && s.positions.size(0) >= 1,
                  "StickMotion positions must be [T, J, 3]");
      TORCH_CHECK(static_cast<int64_t>(s.parents.size()) == s.positions.size(1), "StickMotion parents size");
      projected.push_back(project(s));
    }
    lay = layout(projected, o);
    width = o.panel_width * static_cast<int>(m.size());
    height = o.height;
  }

  int64_t frames() const {
    double longest = 0;
    for (const auto& m : motions) longest = std::max(longest, (m.positions.size(0) - 1) / m.fps);
    return static_cast<int64_t>(std::floor(longest * options.fps + 1e-9)) + 1;
  }

  std::vector<uint8_t> draw(int64_t frame) const {
    const int stride = cairo_format_stride_for_width(CAIRO_FORMAT_ARGB32, width);
    TORCH_CHECK(stride == 4 * width, "unexpected cairo stride");
    std::vector<uint8_t> pixels(static_cast<size_t>(stride) * height);
    cairo_surface_t* surface =
        cairo_image_surface_create_for_data(pixels.data(), CAIRO_FORMAT_ARGB32, width, height, stride);
    cairo_t* cr = cairo_create(surface);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    const double t = frame / options.fps;
    for (size_t i = 0; i < motions.size(); ++i) {
      draw_panel(cr, i, t);
      if (i > 0) {  // a thin rule between panels
        const double px0 = options.panel_width * static_cast<double>(i);
        cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
        cairo_set_line_width(cr, 1);
        cairo_move_to(cr, px0 + 0.5, 0);
        cairo_line_to(cr, px0 + 0.5, height);
        cairo_stroke(cr);
      }
    }
    cairo_destroy(cr);
    cairo_surface_flush(surface);
    cairo_surface_destroy(surface);
    return pixels;
  }

 private:
  // Screen units of one panel (project_three_quarter's) to its pixels.
  struct PanelMap {
    double px0, half_width, cx, cy, mid_y, scale;
    void operator()(double sx, double sy, double& X, double& Y) const {
      X = px0 + half_width + (sx - cx) * scale;
      Y = mid_y - (sy - cy) * scale;
    }
  };

  // Motion i at time t seconds, clipped to its panel: ground, bones, labels.
  void draw_panel(cairo_t* cr, size_t i, double t) const {
    const auto& m = motions[i];
    const auto& p = projected[i];
    std::vector<double> xyz;
    double root[3];
    sample(p, m.fps, t, xyz, root);
    const ScreenPoint root_screen = project_three_quarter(root[0], root[1], root[2]);
    PanelMap map;
    map.px0 = options.panel_width * static_cast<double>(i);
    map.half_width = 0.5 * options.panel_width;
    map.cx = lay.follow[i] ? root_screen.x : lay.centre_x[i];
    map.cy = lay.follow[i] ? root_screen.y + lay.centre_y[i] : lay.centre_y[i];
    map.mid_y = lay.top_margin + 0.5 * (height - lay.top_margin - lay.bottom_margin);
    map.scale = lay.scale;
    cairo_save(cr);
    cairo_rectangle(cr, map.px0, 0, options.panel_width, height);
    cairo_clip(cr);
    draw_ground(cr, map, p.ground, root);
    draw_skeleton(cr, map, m, p.joints, xyz);
    draw_labels(cr, map.px0, m, p.frames, t);
    cairo_restore(cr);
  }

  // A 1 m grid on the floor (height `ground`) around the root.
  static void draw_ground(cairo_t* cr, const PanelMap& to_px, double ground, const double root[3]) {
    cairo_set_source_rgb(cr, 0.82, 0.82, 0.82);
    cairo_set_line_width(cr, 1.0);
    const double step = 100.0, reach = 600.0;
    const double gx = std::round(root[0] / step) * step, gz = std::round(root[2] / step) * step;
    for (double k = -reach; k <= reach; k += step) {
      for (int axis = 0; axis < 2; ++axis) {
        double ax, az, bx, bz;
        if (axis == 0) { ax = gx + k; bx = gx + k; az = gz - reach; bz = gz + reach; }
        else { az = gz + k; bz = gz + k; ax = gx - reach; bx = gx + reach; }
        auto a = project_three_quarter(ax, ground, az), b = project_three_quarter(bx, ground, bz);
        double X0, Y0, X1, Y1;
        to_px(a.x, a.y, X0, Y0);
        to_px(b.x, b.y, X1, Y1);
        cairo_move_to(cr, X0, Y0);
        cairo_line_to(cr, X1, Y1);
      }
    }
    cairo_stroke(cr);
  }

  // Bones far to near so the near limbs stay on top (left blue, right red),
  // then a dot on every joint. `xyz` is [joints * 3] in screen units.
  void draw_skeleton(cairo_t* cr, const PanelMap& to_px, const StickMotion& m, int64_t joints,
                     const std::vector<double>& xyz) const {
    const double lw = std::max(2.0, options.height / 150.0);
    std::vector<std::pair<double, int64_t>> order;
    for (int64_t j = 1; j < joints; ++j) {
      if (m.parents[j] < 0) continue;
      order.push_back({0.5 * (xyz[j * 3 + 2] + xyz[m.parents[j] * 3 + 2]), j});
    }
    std::sort(order.begin(), order.end(), [](auto& a, auto& b) { return a.first > b.first; });
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_set_line_width(cr, lw);
    for (const auto& [depth, j] : order) {
      const int side = m.side.empty() ? 0 : m.side[j];
      if (side < 0) cairo_set_source_rgb(cr, 0.12, 0.42, 0.75);
      else if (side > 0) cairo_set_source_rgb(cr, 0.84, 0.19, 0.15);
      else cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
      double X0, Y0, X1, Y1;
      const int64_t q = m.parents[j];
      to_px(xyz[q * 3], xyz[q * 3 + 1], X0, Y0);
      to_px(xyz[j * 3], xyz[j * 3 + 1], X1, Y1);
      cairo_move_to(cr, X0, Y0);
      cairo_line_to(cr, X1, Y1);
      cairo_stroke(cr);
    }
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    for (int64_t j = 0; j < joints; ++j) {
      double X, Y;
      to_px(xyz[j * 3], xyz[j * 3 + 1], X, Y);
      cairo_arc(cr, X, Y, lw * 0.7, 0, 2 * M_PI);
      cairo_fill(cr);
    }
  }

  // The motion's name on top; time and frame below.
  void draw_labels(cairo_t* cr, double px0, const StickMotion& m, int64_t frames, double t) const {
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(cr, std::max(10.0, lay.top_margin * 0.55));
    cairo_move_to(cr, px0 + 8, lay.top_margin * 0.72);
    cairo_show_text(cr, m.label.c_str());
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, std::max(9.0, lay.bottom_margin * 0.55));
    const int64_t shown = std::min<int64_t>(frames - 1, static_cast<int64_t>(std::llround(t * m.fps)));
    char info[128];
    std::snprintf(info, sizeof info, "t %.2f s   frame %lld/%lld @ %g fps", t, static_cast<long long>(shown + 1),
                  static_cast<long long>(frames), m.fps);
    cairo_move_to(cr, px0 + 8, height - lay.bottom_margin * 0.35);
    cairo_show_text(cr, info);
  }
};

}  // namespace

ScreenPoint project_three_quarter(double x, double y, double z) {
  // Camera direction d (from the scene towards the camera) at azimuth about +Y
  // measured from +Z and elevation above the ground; right = Y x d normalised,
  // up = d x right.
  const double ce = std::cos(kElevation), se = std::sin(kElevation);
  const double ca = std::cos(kAzimuth), sa = std::sin(kAzimuth);
  const double d[3] = {ce * sa, se, ce * ca};
  const double right[3] = {ca, 0, -sa};
  const double up[3] = {d[1] * right[2] - d[2] * right[1], d[2] * right[0] - d[0] * right[2],
                        d[0] * right[1] - d[1] * right[0]};
  return {right[0] * x + right[1] * y + right[2] * z, up[0] * x + up[1] * y + up[2] * z,
          -(d[0] * x + d[1] * y + d[2] * z)};
}

StickMotion stick_motion(const data::Clip& clip, const std::string& label) {
  data::validate_clip(clip);
  StickMotion m;
  m.label = label;
  m.fps = clip.fps;
  m.parents = clip.skeleton.parents;
  for (const auto& name : clip.skeleton.names) m.side.push_back(side_of(name));
  torch::NoGradGuard no_grad;
  m.positions = motion::forward_kinematics(motion::quat_to_matrix(clip.rotations), clip.root_positions, clip.skeleton)
                    .positions.to(torch::kFloat32);
  return m;
}

std::vector<uint8_t> render_stick_frame(const std::vector<StickMotion>& motions, const VideoOptions& options,
                                        int64_t frame) {
  return Renderer(motions, options).draw(frame);
}

int64_t video_frame_count(const std::vector<StickMotion>& motions, const VideoOptions& options) {
  return Renderer(motions, options).frames();
}

void write_stick_video(const std::vector<StickMotion>& motions, const fs::path& out, const VideoOptions& options_in) {
  std::string ext = out.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".mp4" && ext != ".gif") throw Error(out.string() + ": unknown video type '" + ext + "' (use .mp4 or .gif)");
  VideoOptions options = options_in;
  if (ext == ".mp4") {
    options.panel_width += options.panel_width % 2;
    options.height += options.height % 2;
  }
  Renderer renderer(motions, options);
  const int64_t frames = renderer.frames();
  if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
  const fs::path tmp = out.parent_path() / (out.filename().string() + ".tmp." + std::to_string(::getpid()));
  char fps[32];
  std::snprintf(fps, sizeof fps, "%.6g", options.fps);
  const std::string size = std::to_string(renderer.width) + "x" + std::to_string(renderer.height);
#if __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  const char* pix_fmt = "bgra";  // cairo ARGB32 in memory on little-endian machines
#else
  const char* pix_fmt = "argb";
#endif
  std::vector<std::string> argv = {"ffmpeg", "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo",
                                   "-pix_fmt", pix_fmt, "-s", size, "-framerate", fps, "-i", "-"};
  if (ext == ".mp4") {
    for (const char* a : {"-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "20", "-movflags", "+faststart", "-f", "mp4"})
      argv.push_back(a);
  } else {
    for (const char* a : {"-vf", "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse=dither=bayer",
                          "-loop", "0", "-f", "gif"})
      argv.push_back(a);
  }
  argv.push_back(tmp.string());
  try {
    run_program(argv, out.string(), "ffmpeg", [&](const std::function<bool(const void*, size_t)>& write) {
      for (int64_t f = 0; f < frames; ++f) {
        auto pixels = renderer.draw(f);
        if (!write(pixels.data(), pixels.size())) break;  // ffmpeg died: its stderr says why
        if (options.progress) options.progress(f + 1, frames);
      }
    });
    if (!fs::exists(tmp) || fs::file_size(tmp) == 0) throw Error(out.string() + ": ffmpeg wrote nothing");
    fs::rename(tmp, out);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

}  // namespace funphase::viz
